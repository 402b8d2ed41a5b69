"""The ``$<body>*hh\r\n`` ASCII sentence both the TCM2-20 (PNI and NMEA forms) and the Andros
link's placeholder encoder use: one home for its XOR checksum and framing."""

from __future__ import annotations


def checksum(body: bytes) -> int:
    """XOR of the bytes between ``$`` and ``*``."""
    c = 0
    for b in body:
        c ^= b
    return c


def wrap(body: str) -> bytes:
    """``$`` + body + ``*`` + two hex digits of the checksum + CR LF."""
    raw = body.encode("ascii")
    return b"$" + raw + b"*" + f"{checksum(raw):02X}".encode("ascii") + b"\r\n"
