"""Field layouts: how a message's data buffer maps to named engineering values.

A :class:`Layout` is compiled once per (message class, presence vector) into a precompiled
``struct.Struct`` plus a tuple of per-field conversions, so encoding and decoding do no reflection
per call. Presence vectors follow JAUS RA 3.3 (and thesis tables 3-2, 3-4, A-2): bit k set means
field k (in declaration order) is on the wire. Bits beyond the declared fields are reserved: they say
nothing about the data, but they are kept as received on decode and written back on encode, because
OpenJAUS initialises every presence vector to all ones (``JAUS_*_PRESENCE_VECTOR_ALL_ON``, 0xFFFF) and
a decode -> encode round trip of its bytes must be byte-identical.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from jaus_codec import scaled as sc
from jaus_codec.errors import DataLengthError, EncodeError, InvalidFieldError

SCALED, RAW, ENUM, FLOAT, TIME = range(5)

_STRUCT_ERRORS = (struct.error, TypeError, ValueError, OverflowError)


@dataclass(frozen=True)
class TimeStamp:
    """JAUS time stamp (OpenJAUS jausTime.h): ms bits 0-9, s 10-15, min 16-21, h 22-26, day 27-31."""

    millisec: int = 0
    second: int = 0
    minute: int = 0
    hour: int = 0
    day: int = 0

    _WIDTHS = (
        ("millisec", 0, 0x3FF),
        ("second", 10, 0x3F),
        ("minute", 16, 0x3F),
        ("hour", 22, 0x1F),
        ("day", 27, 0x1F),
    )

    def __post_init__(self) -> None:
        for name, _shift, mask in self._WIDTHS:
            value = getattr(self, name)
            if type(value) is not int or not 0 <= value <= mask:
                raise EncodeError(f"time_stamp {name} must be an integer in 0..{mask}, got {value!r}")

    def pack(self) -> int:
        return self.millisec | self.second << 10 | self.minute << 16 | self.hour << 22 | self.day << 27

    @classmethod
    def unpack(cls, raw: int) -> TimeStamp:
        stamp = object.__new__(cls)
        stamp.__dict__.update(
            millisec=raw & 0x3FF,
            second=(raw >> 10) & 0x3F,
            minute=(raw >> 16) & 0x3F,
            hour=(raw >> 22) & 0x1F,
            day=(raw >> 27) & 0x1F,
        )
        return stamp


@dataclass(frozen=True)
class FieldSpec:
    """One data field: its name, struct code and conversion."""

    name: str
    kind: int
    fmt: str
    lo: float = 0.0
    hi: float = 0.0
    scale: float = 1.0
    bias: float = 0.0
    allowed: frozenset[int] | None = None
    mask: int | None = None


def scaled(name: str, kind: sc.ScaledType, lo: float, hi: float) -> FieldSpec:
    scale, bias = sc.scale_and_bias(kind, lo, hi)
    return FieldSpec(name, SCALED, kind.fmt, lo, hi, scale, bias)


def raw(name: str, fmt: str, mask: int | None = None) -> FieldSpec:
    return FieldSpec(name, RAW, fmt, mask=mask)


def enum(name: str, fmt: str, allowed: range | set[int]) -> FieldSpec:
    return FieldSpec(name, ENUM, fmt, allowed=frozenset(allowed))


def float32(name: str) -> FieldSpec:
    return FieldSpec(name, FLOAT, "f")


def time_stamp(name: str) -> FieldSpec:
    return FieldSpec(name, TIME, "I")


def _bad(name: str, why: str) -> EncodeError:
    return EncodeError(f"{name} {why}")


def _undefined(name: str, value: int) -> InvalidFieldError:
    return InvalidFieldError(f"{name}: undefined value {value}")


class _Plan:
    """The compiled form of one set of present fields: generated encode/decode functions.

    The functions are generated once per (layout, presence vector), like dataclasses generates
    ``__init__``: straight-line code with the scale, bias and limits bound as constants, so a call
    does no per-field dispatch.
    """

    __slots__ = ("decode", "encode", "size", "struct")

    def __init__(self, specs: tuple[FieldSpec, ...], prefix: str) -> None:
        self.struct = struct.Struct("<" + prefix + "".join(s.fmt for s in specs))
        self.size = self.struct.size
        env: dict[str, object] = {
            "_unpack": self.struct.unpack_from,
            "_pack": self.struct.pack,
            "_stamp": TimeStamp.unpack,
            "TimeStamp": TimeStamp,
            "_bad": _bad,
            "_undefined": _undefined,
        }
        names = [f"v{i}" for i in range(len(specs))]
        dec_values = []
        dec_checks = []
        enc = []
        for i, spec in enumerate(specs):
            v = names[i]
            env[f"S{i}"], env[f"B{i}"], env[f"L{i}"], env[f"H{i}"] = spec.scale, spec.bias, spec.lo, spec.hi
            env[f"A{i}"], env[f"M{i}"] = spec.allowed, spec.mask
            env[f"N{i}"] = spec.name
            enc.append(f"    {v} = values[N{i}]")
            enc.append(f"    if {v} is None: raise _bad(N{i}, 'is on the wire (presence vector) but None')")
            if spec.kind == SCALED:
                dec_values.append(f"{v} * S{i} + B{i}")
                enc.append(f"    if {v} != {v}: raise _bad(N{i}, 'is NaN')")
                enc.append(f"    if {v} < L{i}: {v} = L{i}")
                enc.append(f"    elif {v} > H{i}: {v} = H{i}")
                enc.append(f"    {v} = int(({v} - B{i}) / S{i} + 0.5)")
            elif spec.kind == RAW:
                # ``mask`` (a query's presence vector) names the defined bits; reserved ones pass through.
                dec_values.append(v)
                enc.append(f"    if type({v}) is not int: raise _bad(N{i}, 'must be an integer')")
            elif spec.kind == ENUM:
                dec_values.append(v)
                dec_checks.append(f"    if {v} not in A{i}: raise _undefined(N{i}, {v})")
                enc.append(f"    if {v} not in A{i}: raise _bad(N{i}, 'has an undefined value')")
            elif spec.kind == FLOAT:
                dec_values.append(v)
                enc.append(f"    {v} = float({v})")
            else:
                dec_values.append(f"_stamp({v})")
                enc.append(f"    if not isinstance({v}, TimeStamp): raise _bad(N{i}, 'must be a TimeStamp')")
                enc.append(f"    {v} = {v}.pack()")
        head = ["_pv"] if prefix else []
        targets = ", ".join([*head, *names]) + ("," if len(head) + len(names) == 1 else "")
        lines = ["def decode(data, offset, out):"]
        if targets:
            lines.append(f"    {targets} = _unpack(data, offset)")
        lines += dec_checks
        if names:
            items = ", ".join(f"{spec.name!r}: {expr}" for spec, expr in zip(specs, dec_values, strict=False))
            lines.append(f"    out.update({{{items}}})")
        lines.append("    return out")
        lines.append("def encode(values, pv):")
        lines += enc
        lines.append(f"    return _pack({', '.join([*(['pv'] if prefix else []), *names])})")
        exec("\n".join(lines), env)
        self.decode = env["decode"]
        self.encode = env["encode"]


class Layout:
    """The data buffer of a message: fixed fields, or a presence vector then optional fields."""

    def __init__(self, fields: tuple[FieldSpec, ...], *, presence: str | None = None) -> None:
        self.fields = fields
        self.names = tuple(f.name for f in fields)
        self.presence = presence
        self.mask = (1 << len(fields)) - 1 if presence else 0
        #: Largest presence vector the wire type holds (reserved bits included).
        self.pv_max = (1 << (8 * struct.calcsize("<" + presence))) - 1 if presence else 0
        self._plans: dict[int, _Plan] = {}
        self._fixed = None if presence else _Plan(fields, "")
        self._presence_of = self._compile_presence()

    def plan(self, pv: int) -> _Plan:
        plan = self._plans.get(pv)
        if plan is None:
            present = tuple(f for bit, f in enumerate(self.fields) if pv >> bit & 1)
            plan = self._plans[pv] = _Plan(present, self.presence or "")
        return plan

    def present(self, pv: int) -> tuple[str, ...]:
        """Names of the fields a presence vector puts on the wire (reserved bits say nothing)."""
        return tuple(name for bit, name in enumerate(self.names) if pv >> bit & 1)

    def _compile_presence(self):
        terms = " | ".join(f"(values[{name!r}] is not None) << {bit}" for bit, name in enumerate(self.names))
        env: dict[str, object] = {}
        exec(f"def presence_of(values):\n    return {terms or '0'}\n", env)  # names are constant field names
        return env["presence_of"]

    # -- decoding ---------------------------------------------------------------------------------
    def decode(self, data: bytes, offset: int, out: dict[str, object]) -> None:
        """Fill ``out`` with the fields of ``data[offset:]`` (absent optional fields stay as they are)."""
        size = len(data) - offset
        if self.presence:
            if size < 2:
                raise DataLengthError(f"{size} data bytes: no room for the presence vector")
            received = data[offset] | data[offset + 1] << 8
            pv = received & self.mask
            plan = self._plans.get(pv) or self.plan(pv)
            if size != plan.size:
                raise DataLengthError(
                    f"presence vector 0x{received:04X} needs {plan.size} data bytes, got {size}"
                )
            out["presence_vector"] = received  # as received, reserved bits included
        else:
            plan = self._fixed  # type: ignore[assignment]
            if size != plan.size:
                raise DataLengthError(f"expected {plan.size} data bytes, got {size}")
        plan.decode(data, offset, out)

    # -- encoding ---------------------------------------------------------------------------------
    def encode(self, values: dict[str, object], pv: int | None = None) -> bytes:
        """The data buffer for ``values``; for presence layouts ``pv`` (None: from the non-None fields)."""
        if self.presence:
            if pv is None:
                pv = self._presence_of(values)
            elif type(pv) is not int or not 0 <= pv <= self.pv_max:
                raise EncodeError(f"presence_vector {pv!r}: must be an integer 0..0x{self.pv_max:X}")
            defined = pv & self.mask
            plan = self._plans.get(defined) or self.plan(defined)
        else:
            plan = self._fixed  # type: ignore[assignment]
        try:
            return plan.encode(values, pv)
        except EncodeError:
            raise
        except _STRUCT_ERRORS as exc:
            raise EncodeError(f"cannot encode: {exc}") from None
