"""The CLI's JSON form of a message (issue 2): ``{"message", "header", "fields"}``.

On decode, ``fields`` holds the presence vector and the present fields only, in engineering units.
On encode, header keys may be left out (priority 6, version 2, addresses 0, data size computed) and
``fields`` may hold any field: the presence vector, when given, decides what goes on the wire.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from jaus_codec.errors import EncodeError
from jaus_codec.fields import TimeStamp
from jaus_codec.header import NULL_ADDRESS, Address, Header
from jaus_codec.messages import BY_NAME, Message, Unknown, _Behavior

ADDRESS_KEYS = ("subsystem", "node", "component", "instance")
TIME_KEYS = ("millisec", "second", "minute", "hour", "day")


def _address_json(address: Address) -> dict[str, int]:
    return {
        "subsystem": address.subsystem,
        "node": address.node,
        "component": address.component,
        "instance": address.instance,
    }


def header_to_json(header: Header) -> dict[str, Any]:
    return {
        "priority": header.priority,
        "ack_nak": header.ack_nak,
        "service_connection": header.service_connection,
        "experimental": header.experimental,
        "version": header.version,
        "command_code": header.command_code,
        "destination": _address_json(header.destination),
        "source": _address_json(header.source),
        "data_size": header.data_size,
        "data_flag": header.data_flag,
        "sequence_number": header.sequence_number,
    }


def fields_to_json(message: Message) -> dict[str, Any]:
    """The present fields of ``message`` (None fields left out), JSON-ready."""
    if isinstance(message, Unknown):
        return {"data_hex": bytes(message.data).hex()}
    out: dict[str, Any] = {}
    for name, value in message.__dict__.items():
        if value is None or (isinstance(message, Unknown) and name == "command_code"):
            continue
        out[name] = _jsonable(value)
    return out


def _jsonable(value: Any) -> Any:
    """Nested values of the structured messages: dataclasses as objects, tuples as lists, bytes as hex."""
    if isinstance(value, TimeStamp):
        return {key: getattr(value, key) for key in TIME_KEYS}
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return value


def to_json(header: Header, message: Message) -> dict[str, Any]:
    """The JSON form of a decoded message."""
    return {
        "message": type(message).__name__,
        "header": header_to_json(header),
        "fields": fields_to_json(message),
    }


def _dict(value: object, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise EncodeError(f"{what} must be a JSON object")
    return value


def _address_from_json(value: object, what: str) -> Address:
    obj = _dict(value, what)
    extra = set(obj) - set(ADDRESS_KEYS)
    if extra:
        raise EncodeError(f"{what}: unknown keys {sorted(extra)}")
    return Address(**{key: obj.get(key, 0) for key in ADDRESS_KEYS})


def header_from_json(value: object) -> Header:
    obj = _dict(value, "header")
    extra = set(obj) - set(Header.FIELDS)
    if extra:
        raise EncodeError(f"header: unknown keys {sorted(extra)}")
    values = dict(obj)
    for key in ("destination", "source"):
        values[key] = _address_from_json(obj[key], key) if key in obj else NULL_ADDRESS
    return Header(**values)


def from_json(obj: object) -> tuple[Header, Message]:
    """``(Header, message)`` of the JSON form; raises :class:`EncodeError` on anything malformed.

    The header's command code and data size are left as given (0 when absent); :func:`jaus_codec.pack`
    computes them and refuses ones that disagree with the message.
    """
    obj = _dict(obj, "message line")
    extra = set(obj) - {"message", "header", "fields"}
    if extra:
        raise EncodeError(f"unknown keys {sorted(extra)}")
    name = obj.get("message")
    cls = BY_NAME.get(name) if isinstance(name, str) else None
    if cls is None:
        raise EncodeError(f"unknown message name {name!r}")
    header = header_from_json(obj.get("header", {}))
    fields = dict(_dict(obj.get("fields", {}), "fields"))
    if cls is Unknown:
        unknown = set(fields) - {"data_hex"}
        if unknown:
            raise EncodeError(f"Unknown: unknown fields {sorted(unknown)}")
        data_hex = fields.get("data_hex", "")
        if not isinstance(data_hex, str):
            raise EncodeError("data_hex must be a string")
        try:
            data = bytes.fromhex(data_hex)
        except ValueError:
            raise EncodeError("data_hex is not hex") from None
        return header, Unknown(command_code=header.command_code, data=data)
    unknown = set(fields) - set(cls.FIELD_NAMES)
    if unknown:
        raise EncodeError(f"{name}: unknown fields {sorted(unknown)}")
    if issubclass(cls, _Behavior) and "behavior" not in fields and header.command_code:
        fields["behavior"] = header.command_code - cls.CODE_BASE
    if "time_stamp" in fields and fields["time_stamp"] is not None:
        stamp = _dict(fields["time_stamp"], "time_stamp")
        bad = set(stamp) - set(TIME_KEYS)
        if bad:
            raise EncodeError(f"time_stamp: unknown keys {sorted(bad)}")
        fields["time_stamp"] = TimeStamp(**stamp)
    try:
        return header, cls(**cls.fields_from_json(fields))
    except TypeError as exc:
        raise EncodeError(f"{name}: {exc}") from None
