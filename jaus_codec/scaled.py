"""JAUS scaled integers, bit for bit as OpenJAUS 3.3 ``libjaus/src/type/jaus*.c``.

OpenJAUS (``jausShortFromDouble`` and friends) computes ``scaleFactor = (max - min) / RANGE`` with
the RANGE constants of its headers (note: 65534 for short and 4294967294 for int and unsigned int,
"incorrect, but as defined by JAUS"; 255 for byte, 65535 for unsigned short); the bias is
``(max + min) / 2`` for the signed types and ``min`` for the unsigned ones. Encoding clamps the value
to [min, max], then returns ``(type)((value - bias) / scaleFactor + 0.5)``: a C cast, which truncates
toward zero, so negative values round up (-4.5 -> -4), not to nearest. Decoding is
``raw * scaleFactor + bias``. This module reproduces exactly those double operations; NaN (undefined
behaviour in C) is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from jaus_codec.errors import EncodeError

BYTE_RANGE = 255.0
SHORT_RANGE = 65534.0
INTEGER_RANGE = 4294967294.0
UNSIGNED_SHORT_RANGE = 65535.0
UNSIGNED_INTEGER_RANGE = 4294967294.0

#: JAUS_PI of OpenJAUS jaus.h (3.14159265358979323846), the same double as math.pi.
JAUS_PI = math.pi


@dataclass(frozen=True)
class ScaledType:
    """One JAUS integer type used as a scaled integer: struct code, RANGE and which bias rule."""

    name: str
    fmt: str
    range: float
    signed: bool
    raw_min: int
    raw_max: int


BYTE = ScaledType("byte", "B", BYTE_RANGE, False, 0, 255)
SHORT = ScaledType("short", "h", SHORT_RANGE, True, -32768, 32767)
INTEGER = ScaledType("integer", "i", INTEGER_RANGE, True, -(2**31), 2**31 - 1)
UNSIGNED_SHORT = ScaledType("unsigned_short", "H", UNSIGNED_SHORT_RANGE, False, 0, 65535)
UNSIGNED_INTEGER = ScaledType("unsigned_integer", "I", UNSIGNED_INTEGER_RANGE, False, 0, 2**32 - 1)


def scale_and_bias(kind: ScaledType, lo: float, hi: float) -> tuple[float, float]:
    """``(scaleFactor, bias)`` exactly as the reference computes them."""
    scale = (hi - lo) / kind.range
    bias = (hi + lo) / 2.0 if kind.signed else lo
    return scale, bias


def from_double(kind: ScaledType, value: float, lo: float, hi: float) -> int:
    """Engineering value -> wire integer (``jaus<Type>FromDouble``)."""
    value = float(value)
    if value != value:
        raise EncodeError("NaN cannot be encoded as a scaled integer")
    scale, bias = scale_and_bias(kind, lo, hi)
    if value < lo:
        value = lo
    if value > hi:
        value = hi
    raw = int((value - bias) / scale + 0.5)
    # Cannot happen for finite clamped values; guard the C cast's undefined behaviour anyway.
    return min(max(raw, kind.raw_min), kind.raw_max)


def to_double(kind: ScaledType, raw: int, lo: float, hi: float) -> float:
    """Wire integer -> engineering value (``jaus<Type>ToDouble``)."""
    scale, bias = scale_and_bias(kind, lo, hi)
    return raw * scale + bias


def byte_from_double(value: float, lo: float, hi: float) -> int:
    return from_double(BYTE, value, lo, hi)


def byte_to_double(raw: int, lo: float, hi: float) -> float:
    return to_double(BYTE, raw, lo, hi)


def short_from_double(value: float, lo: float, hi: float) -> int:
    return from_double(SHORT, value, lo, hi)


def short_to_double(raw: int, lo: float, hi: float) -> float:
    return to_double(SHORT, raw, lo, hi)


def integer_from_double(value: float, lo: float, hi: float) -> int:
    return from_double(INTEGER, value, lo, hi)


def integer_to_double(raw: int, lo: float, hi: float) -> float:
    return to_double(INTEGER, raw, lo, hi)


def unsigned_short_from_double(value: float, lo: float, hi: float) -> int:
    return from_double(UNSIGNED_SHORT, value, lo, hi)


def unsigned_short_to_double(raw: int, lo: float, hi: float) -> float:
    return to_double(UNSIGNED_SHORT, raw, lo, hi)


def unsigned_integer_from_double(value: float, lo: float, hi: float) -> int:
    return from_double(UNSIGNED_INTEGER, value, lo, hi)


def unsigned_integer_to_double(raw: int, lo: float, hi: float) -> float:
    return to_double(UNSIGNED_INTEGER, raw, lo, hi)
