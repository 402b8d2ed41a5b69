"""Dynamic configuration and event messages (RA 3.3), whose data are lists or carry other messages.

These are what a node manager uses to find out who is on the network: Query/Report Identification,
Configuration and Services, and the events it creates to hear about configuration changes. Layouts
are byte for byte those of OpenJAUS 3.3 libjaus (``src/message/.../<name>Message.c``, named per class
below); each class packs and unpacks itself with ``struct`` because the data are counted lists.
Decoding is strict: a count or a presence bit that needs more bytes than the data holds, or bytes
left over, raise :class:`~jaus_codec.errors.DataLengthError`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

from jaus_codec import scaled as sc
from jaus_codec.errors import DataLengthError, EncodeError, InvalidFieldError
from jaus_codec.messages import EMPTY, REGISTRY, Message, _finish

# queryIdentificationMessage.h JAUS_QUERY_FIELD_*: what a Query/Report Identification is about.
IDENTIFY_SYSTEM, IDENTIFY_SUBSYSTEM, IDENTIFY_NODE, IDENTIFY_COMPONENT = 1, 2, 3, 4
# queryConfigurationMessage.h: JAUS_SUBSYSTEM_CONFIGURATION, JAUS_NODE_CONFIGURATION.
CONFIGURATION_SUBSYSTEM, CONFIGURATION_NODE = 2, 3
#: jaus.h JAUS_IDENTIFICATION_LENGTH_BYTES: Report Identification's string field is 80 bytes,
#: NUL-padded; OpenJAUS keeps at most 79 characters (the last byte is always NUL).
IDENTIFICATION_BYTES = 80
#: createEventMessage.h EVENT_*_TYPE: 0 periodic, 1 every change, 2 first change, 3 first change in
#: and out of the boundary, 4 periodic without repeats, 5 one time on demand.
EVENT_PERIODIC, EVENT_EVERY_CHANGE = 0, 1
#: confirmEventRequestMessage.h: 0 successful, 1 periodic unsupported, 2 change based unsupported,
#: 3 connection refused, 4 invalid event, 5 message unsupported.
EVENT_SUCCESSFUL, EVENT_CONNECTION_REFUSED, EVENT_INVALID, EVENT_MESSAGE_UNSUPPORTED = 0, 3, 4, 5
#: Event rates: scaled unsigned short 0..1092 Hz, as for service connections (createEventMessage.c).
_RATE = (sc.UNSIGNED_SHORT, 0.0, 1092.0)
#: jausEventLimit.h: the value's wire size by data type (0 byte, 1 short, 2 integer, 3 long,
#: 4 unsigned short, 5 unsigned integer, 6 unsigned long, 7 float, 8 double, 9 RGB).
EVENT_LIMIT_SIZES = {0: 1, 1: 2, 2: 4, 3: 8, 4: 2, 5: 4, 6: 8, 7: 4, 8: 8, 9: 3}

_STRUCT_ERRORS = (struct.error, TypeError, ValueError, OverflowError)


class _Reader:
    """Sequential little-endian reads from a data buffer; running short is a DataLengthError."""

    __slots__ = ("data", "offset", "what")

    def __init__(self, data: bytes, offset: int, what: str) -> None:
        self.data, self.offset, self.what = data, offset, what

    def take(self, fmt: str) -> Any:
        size = struct.calcsize("<" + fmt)
        if self.offset + size > len(self.data):
            raise DataLengthError(f"{self.what}: data ends inside a field")
        values = struct.unpack_from("<" + fmt, self.data, self.offset)
        self.offset += size
        return values if len(values) > 1 else values[0]

    def raw(self, size: int) -> bytes:
        if self.offset + size > len(self.data):
            raise DataLengthError(f"{self.what}: {size} bytes announced, {len(self.data) - self.offset} left")
        chunk = bytes(self.data[self.offset : self.offset + size])
        self.offset += size
        return chunk

    def rest(self) -> bytes:
        return self.raw(len(self.data) - self.offset)

    def end(self) -> None:
        if self.offset != len(self.data):
            raise DataLengthError(f"{self.what}: {len(self.data) - self.offset} bytes left over")


class _Structured(Message):
    """A message that packs and unpacks itself (``_pack`` / ``_unpack``)."""

    LAYOUT = EMPTY

    def _pack(self) -> bytes:
        return b""

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        return {}

    def pack_data(self) -> bytes:
        try:
            return self._pack()
        except EncodeError:
            raise
        except _STRUCT_ERRORS as exc:
            raise EncodeError(f"{type(self).__name__}: cannot encode: {exc}") from None

    @classmethod
    def from_data(cls, data: bytes, command_code: int, offset: int = 0) -> Message:
        reader = _Reader(data, offset, cls.__name__)
        values = cls._unpack(reader)
        reader.end()
        message = object.__new__(cls)
        message.__dict__.update(cls._TEMPLATE)
        message.__dict__.update(values)
        return message

    def present(self) -> tuple[str, ...]:
        return tuple(name for name in self.FIELD_NAMES if self.__dict__.get(name) is not None)


def _register(code: int):
    def wrap(cls: type[Message]) -> type[Message]:
        cls.COMMAND_CODE = code
        _finish(cls)
        REGISTRY[code] = (cls, {})
        return cls

    return wrap


def _u(fmt: str, value: object, name: str) -> bytes:
    if type(value) is not int:
        raise EncodeError(f"{name} must be an integer, got {value!r}")
    try:
        return struct.pack("<" + fmt, value)
    except struct.error:
        raise EncodeError(f"{name} {value} does not fit the field") from None


def _rate_to_wire(value: object, name: str) -> int:
    if not isinstance(value, (int, float)) or value != value:
        raise EncodeError(f"{name} must be a number of hertz, got {value!r}")
    return sc.from_double(_RATE[0], float(value), _RATE[1], _RATE[2])


def _rate_from_wire(raw: int) -> float:
    return sc.to_double(_RATE[0], raw, _RATE[1], _RATE[2])


def _hex_bytes(value: object, name: str) -> bytes | None:
    if value is None or isinstance(value, (bytes, bytearray)):
        return None if value is None else bytes(value)
    if not isinstance(value, str):
        raise EncodeError(f"{name} must be a hex string")
    try:
        return bytes.fromhex(value)
    except ValueError:
        raise EncodeError(f"{name} is not hex") from None


# --- identification (queryIdentificationMessage.c, reportIdentificationMessage.c) -------------------
@_register(0x2B00)
@dataclass(frozen=True)
class QueryIdentification(_Structured):
    """``query_type``: 1 system, 2 subsystem, 3 node, 4 component (one byte)."""

    query_type: int = IDENTIFY_COMPONENT

    def _pack(self) -> bytes:
        return _u("B", self.query_type, "query_type")

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        return {"query_type": reader.take("B")}


@_register(0x4B00)
@dataclass(frozen=True)
class ReportIdentification(_Structured):
    """Byte query type, byte authority, unsigned short type, then 80 bytes of NUL-padded text.

    ``type`` is RA 3.3's subsystem type (10001.. vehicle, 20001.. OCU, 40001.. node, 0 unused).
    Decoding accepts 4..84 data bytes (the text ends at its first NUL); encoding writes all 84, as
    OpenJAUS does, so its reports round-trip byte for byte.
    """

    query_type: int = IDENTIFY_COMPONENT
    authority: int = 0
    type: int = 0
    identification: str = ""

    def _pack(self) -> bytes:
        if not isinstance(self.identification, str):
            raise EncodeError("identification must be a string")
        try:
            text = self.identification.encode("ascii")
        except UnicodeEncodeError:
            raise EncodeError("identification must be ASCII") from None
        if len(text) >= IDENTIFICATION_BYTES or b"\0" in text:
            raise EncodeError(f"identification must be at most {IDENTIFICATION_BYTES - 1} characters, no NUL")
        head = _u("B", self.query_type, "query_type") + _u("B", self.authority, "authority")
        return head + _u("H", self.type, "type") + text.ljust(IDENTIFICATION_BYTES, b"\0")

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        query_type, authority, kind = reader.take("BBH")
        text = reader.rest()
        if len(text) > IDENTIFICATION_BYTES:
            raise DataLengthError(f"identification of {len(text)} bytes, at most {IDENTIFICATION_BYTES}")
        return {
            "query_type": query_type,
            "authority": authority,
            "type": kind,
            "identification": text.split(b"\0", 1)[0].decode("latin-1"),
        }


# --- configuration (queryConfigurationMessage.c, reportConfigurationMessage.c) ---------------------
@_register(0x2B01)
@dataclass(frozen=True)
class QueryConfiguration(_Structured):
    """``query_field``: 2 subsystem configuration, 3 node configuration (one byte)."""

    query_field: int = CONFIGURATION_NODE

    def _pack(self) -> bytes:
        return _u("B", self.query_field, "query_field")

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        return {"query_field": reader.take("B")}


@dataclass(frozen=True)
class ComponentInstance:
    component_id: int
    instance_id: int = 1


@dataclass(frozen=True)
class NodeConfiguration:
    node_id: int
    components: tuple[ComponentInstance, ...] = ()


@_register(0x4B01)
@dataclass(frozen=True)
class ReportConfiguration(_Structured):
    """Byte node count; per node: byte node ID, byte component count, then (component ID, instance
    ID) byte pairs. A node-level report holds one node; a subsystem-level one every node."""

    nodes: tuple[NodeConfiguration, ...] = ()

    def _pack(self) -> bytes:
        out = [_u("B", len(self.nodes), "node count")]
        for node in self.nodes:
            if not isinstance(node, NodeConfiguration):
                raise EncodeError("nodes must be NodeConfiguration objects")
            out += [_u("B", node.node_id, "node_id"), _u("B", len(node.components), "component count")]
            for cmpt in node.components:
                if not isinstance(cmpt, ComponentInstance):
                    raise EncodeError("components must be ComponentInstance objects")
                out += [_u("B", cmpt.component_id, "component_id"), _u("B", cmpt.instance_id, "instance_id")]
        return b"".join(out)

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        nodes = []
        for _ in range(reader.take("B")):
            node_id, count = reader.take("BB")
            comps = tuple(ComponentInstance(*reader.take("BB")) for _ in range(count))
            nodes.append(NodeConfiguration(node_id, comps))
        return {"nodes": tuple(nodes)}

    @classmethod
    def fields_from_json(cls, fields: dict[str, object]) -> dict[str, object]:
        try:
            nodes = tuple(
                NodeConfiguration(
                    n["node_id"], tuple(ComponentInstance(**c) for c in n.get("components", ()))
                )
                for n in fields.get("nodes", ())  # type: ignore[union-attr]
            )
        except (TypeError, KeyError, AttributeError) as exc:
            raise EncodeError(f"ReportConfiguration.nodes: {exc}") from None
        return {**fields, "nodes": nodes}


# --- services (queryServicesMessage.c, reportServicesMessage.c, jausService.c) ---------------------
@_register(0x2B03)
@dataclass(frozen=True)
class QueryServices(_Structured):
    pass


@dataclass(frozen=True)
class ServiceMessage:
    """One message a service accepts or sends, with the presence vector it supports (0: none)."""

    command_code: int
    presence_vector: int = 0


@dataclass(frozen=True)
class Service:
    """``type``: 0 for the core messages, else the component ID whose messages these are."""

    type: int
    inputs: tuple[ServiceMessage, ...] = ()
    outputs: tuple[ServiceMessage, ...] = ()


@_register(0x4B03)
@dataclass(frozen=True)
class ReportServices(_Structured):
    """Byte service count; per service: unsigned short type, byte input count, (unsigned short code,
    unsigned integer presence vector) per input, byte output count, the same per output."""

    services: tuple[Service, ...] = ()

    def _pack(self) -> bytes:
        out = [_u("B", len(self.services), "service count")]
        for service in self.services:
            if not isinstance(service, Service):
                raise EncodeError("services must be Service objects")
            out.append(_u("H", service.type, "service type"))
            for side in (service.inputs, service.outputs):
                out.append(_u("B", len(side), "message count"))
                for m in side:
                    if not isinstance(m, ServiceMessage):
                        raise EncodeError("service messages must be ServiceMessage objects")
                    out += [
                        _u("H", m.command_code, "command_code"),
                        _u("I", m.presence_vector, "presence_vector"),
                    ]
        return b"".join(out)

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        services = []
        for _ in range(reader.take("B")):
            kind = reader.take("H")
            inputs = tuple(ServiceMessage(*reader.take("HI")) for _ in range(reader.take("B")))
            outputs = tuple(ServiceMessage(*reader.take("HI")) for _ in range(reader.take("B")))
            services.append(Service(kind, inputs, outputs))
        return {"services": tuple(services)}

    @classmethod
    def fields_from_json(cls, fields: dict[str, object]) -> dict[str, object]:
        try:
            services = tuple(
                Service(
                    s["type"],
                    tuple(ServiceMessage(**m) for m in s.get("inputs", ())),
                    tuple(ServiceMessage(**m) for m in s.get("outputs", ())),
                )
                for s in fields.get("services", ())  # type: ignore[union-attr]
            )
        except (TypeError, KeyError, AttributeError) as exc:
            raise EncodeError(f"ReportServices.services: {exc}") from None
        return {**fields, "services": services}


# --- events (createEventMessage.c, confirmEventRequestMessage.c, cancelEventMessage.c, eventMessage.c)
@dataclass(frozen=True)
class EventLimit:
    """A Create Event limit: byte data type (jausEventLimit.h), then the value's bytes as sent."""

    data_type: int
    value: bytes

    def pack(self) -> bytes:
        size = EVENT_LIMIT_SIZES.get(self.data_type)
        if size is None:
            raise EncodeError(f"event limit data type {self.data_type!r} is undefined")
        if not isinstance(self.value, (bytes, bytearray)) or len(self.value) != size:
            raise EncodeError(f"event limit of type {self.data_type} needs {size} value bytes")
        return bytes([self.data_type]) + bytes(self.value)

    @classmethod
    def read(cls, reader: _Reader) -> EventLimit:
        kind = reader.take("B")
        size = EVENT_LIMIT_SIZES.get(kind)
        if size is None:
            raise InvalidFieldError(f"event limit: undefined data type {kind}")
        return cls(kind, reader.raw(size))


_CREATE_OPTIONAL = (
    ("event_boundary", "B"),
    ("limit_data_field", "B"),
    ("lower_limit", "limit"),
    ("upper_limit", "limit"),
    ("state_limit", "limit"),
    ("requested_minimum_rate_hz", "rate"),
    ("requested_update_rate_hz", "rate"),
    ("query_message", "message"),
)


@_register(0x01F0)
@dataclass(frozen=True)
class CreateEvent(_Structured):
    """Byte presence vector, byte request ID, unsigned short report code, byte event type, then by
    presence bit 0..7: boundary (byte), limit data field (byte), lower, upper and state limits
    (:class:`EventLimit`), minimum and requested rates (scaled unsigned short 0..1092 Hz), and the
    query message's data (unsigned integer size, then the bytes; the query's code is the report's
    complement). An OpenJAUS node manager sends presence vector 0x80: every change of the report
    Report Configuration, its query data the one byte of Query Configuration."""

    presence_vector: int | None = None
    request_id: int = 0
    report_message_code: int = 0
    event_type: int = EVENT_EVERY_CHANGE
    event_boundary: int | None = None
    limit_data_field: int | None = None
    lower_limit: EventLimit | None = None
    upper_limit: EventLimit | None = None
    state_limit: EventLimit | None = None
    requested_minimum_rate_hz: float | None = None
    requested_update_rate_hz: float | None = None
    query_message: bytes | None = None

    def _pack(self) -> bytes:
        pv = self.presence_vector
        if pv is None:
            pv = sum(
                1 << bit for bit, (name, _) in enumerate(_CREATE_OPTIONAL) if getattr(self, name) is not None
            )
        out = [_u("B", pv, "presence_vector"), _u("B", self.request_id, "request_id")]
        out += [
            _u("H", self.report_message_code, "report_message_code"),
            _u("B", self.event_type, "event_type"),
        ]
        for bit, (name, kind) in enumerate(_CREATE_OPTIONAL):
            if not pv >> bit & 1:
                continue
            value = getattr(self, name)
            if value is None:
                raise EncodeError(f"{name} is on the wire (presence vector) but None")
            if kind == "B":
                out.append(_u("B", value, name))
            elif kind == "limit":
                if not isinstance(value, EventLimit):
                    raise EncodeError(f"{name} must be an EventLimit")
                out.append(value.pack())
            elif kind == "rate":
                out.append(struct.pack("<H", _rate_to_wire(value, name)))
            else:
                if not isinstance(value, (bytes, bytearray)):
                    raise EncodeError("query_message must be bytes (the query's data)")
                out += [struct.pack("<I", len(value)), bytes(value)]
        return b"".join(out)

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        pv, request_id, code, event_type = reader.take("BBHB")
        values: dict[str, object] = {
            "presence_vector": pv,
            "request_id": request_id,
            "report_message_code": code,
            "event_type": event_type,
        }
        for bit, (name, kind) in enumerate(_CREATE_OPTIONAL):
            if not pv >> bit & 1:
                continue
            if kind == "B":
                values[name] = reader.take("B")
            elif kind == "limit":
                values[name] = EventLimit.read(reader)
            elif kind == "rate":
                values[name] = _rate_from_wire(reader.take("H"))
            else:
                values[name] = reader.raw(reader.take("I"))
        return values

    @classmethod
    def fields_from_json(cls, fields: dict[str, object]) -> dict[str, object]:
        out = dict(fields)
        out["query_message"] = _hex_bytes(fields.get("query_message"), "query_message")
        for name in ("lower_limit", "upper_limit", "state_limit"):
            limit = fields.get(name)
            if isinstance(limit, dict):
                out[name] = EventLimit(limit.get("data_type"), _hex_bytes(limit.get("value"), name) or b"")
        return out


@_register(0x01F3)
@dataclass(frozen=True)
class ConfirmEventRequest(_Structured):
    """Byte presence vector, byte request ID, unsigned short message code (the event's report), byte
    event ID, [bit 0: confirmed rate, scaled unsigned short 0..1092 Hz], byte response code.
    OpenJAUS sets the presence vector to 0xFF (reserved bits kept)."""

    presence_vector: int | None = None
    request_id: int = 0
    message_code: int = 0
    event_id: int = 0
    confirmed_update_rate_hz: float | None = None
    response_code: int = EVENT_SUCCESSFUL

    def _pack(self) -> bytes:
        pv = self.presence_vector
        if pv is None:
            pv = int(self.confirmed_update_rate_hz is not None)
        out = [_u("B", pv, "presence_vector"), _u("B", self.request_id, "request_id")]
        out += [_u("H", self.message_code, "message_code"), _u("B", self.event_id, "event_id")]
        if pv & 1:
            if self.confirmed_update_rate_hz is None:
                raise EncodeError("confirmed_update_rate_hz is on the wire (presence vector) but None")
            out.append(
                struct.pack("<H", _rate_to_wire(self.confirmed_update_rate_hz, "confirmed_update_rate_hz"))
            )
        out.append(_u("B", self.response_code, "response_code"))
        return b"".join(out)

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        pv, request_id, code, event_id = reader.take("BBHB")
        rate = _rate_from_wire(reader.take("H")) if pv & 1 else None
        return {
            "presence_vector": pv,
            "request_id": request_id,
            "message_code": code,
            "event_id": event_id,
            "confirmed_update_rate_hz": rate,
            "response_code": reader.take("B"),
        }


@_register(0x01F2)
@dataclass(frozen=True)
class CancelEvent(_Structured):
    """Byte presence vector, byte request ID, [bit 0: unsigned short message code], [bit 1: byte event
    ID]. OpenJAUS's node manager matches the message code against Query Configuration."""

    presence_vector: int | None = None
    request_id: int = 0
    message_code: int | None = None
    event_id: int | None = None

    def _pack(self) -> bytes:
        pv = self.presence_vector
        if pv is None:
            pv = (self.message_code is not None) | (self.event_id is not None) << 1
        out = [_u("B", pv, "presence_vector"), _u("B", self.request_id, "request_id")]
        for bit, name, fmt in ((0, "message_code", "H"), (1, "event_id", "B")):
            if pv >> bit & 1:
                value = getattr(self, name)
                if value is None:
                    raise EncodeError(f"{name} is on the wire (presence vector) but None")
                out.append(_u(fmt, value, name))
        return b"".join(out)

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        pv, request_id = reader.take("BB")
        return {
            "presence_vector": pv,
            "request_id": request_id,
            "message_code": reader.take("H") if pv & 1 else None,
            "event_id": reader.take("B") if pv & 2 else None,
        }


@_register(0x41F1)
@dataclass(frozen=True)
class Event(_Structured):
    """Byte event ID, unsigned short report code, byte event sequence number, unsigned integer size,
    then the report's data (no header): the report an event sends when it fires."""

    event_id: int = 0
    report_message_code: int = 0
    event_sequence_number: int = 0
    report_data: bytes = b""

    def _pack(self) -> bytes:
        if not isinstance(self.report_data, (bytes, bytearray)):
            raise EncodeError("report_data must be bytes")
        return (
            _u("B", self.event_id, "event_id")
            + _u("H", self.report_message_code, "report_message_code")
            + _u("B", self.event_sequence_number, "event_sequence_number")
            + struct.pack("<I", len(self.report_data))
            + bytes(self.report_data)
        )

    @classmethod
    def _unpack(cls, reader: _Reader) -> dict[str, object]:
        event_id, code, seq, size = reader.take("BHBI")
        return {
            "event_id": event_id,
            "report_message_code": code,
            "event_sequence_number": seq,
            "report_data": reader.raw(size),
        }

    @classmethod
    def fields_from_json(cls, fields: dict[str, object]) -> dict[str, object]:
        return {**fields, "report_data": _hex_bytes(fields.get("report_data", b""), "report_data") or b""}


__all__ = [
    "CONFIGURATION_NODE",
    "CONFIGURATION_SUBSYSTEM",
    "EVENT_EVERY_CHANGE",
    "IDENTIFY_COMPONENT",
    "IDENTIFY_NODE",
    "IDENTIFY_SUBSYSTEM",
    "IDENTIFY_SYSTEM",
    "CancelEvent",
    "ComponentInstance",
    "ConfirmEventRequest",
    "CreateEvent",
    "Event",
    "EventLimit",
    "NodeConfiguration",
    "QueryConfiguration",
    "QueryIdentification",
    "QueryServices",
    "ReportConfiguration",
    "ReportIdentification",
    "ReportServices",
    "Service",
    "ServiceMessage",
]
