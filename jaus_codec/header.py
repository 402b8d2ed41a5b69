"""The 16-byte JAUS header (SPEC.md section 2, thesis table 1-1) with the RA 3.3 property bits.

Layout, little-endian, as OpenJAUS 3.3 ``headerToBuffer``/``headerFromBuffer``:
bytes 0-1 message properties (bits 0-3 priority, 4-5 ACK/NAK, 6 service connection, 7 experimental,
8-13 version, 14-15 reserved, ignored on decode); 2-3 command code; 4-7 destination instance,
component, node, subsystem; 8-11 source instance, component, node, subsystem; 12-13 data control
(bits 0-11 data size, bits 12-15 data flag); 14-15 sequence number.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar

from jaus_codec.errors import EncodeError

HEADER_SIZE = 16
#: JAUS_MAX_DATA_SIZE_BYTES of OpenJAUS jausMessage.h: larger data is split into packets.
MAX_DATA_SIZE = 4080
#: JAUS_VERSION_3_2 == JAUS_VERSION_3_3 == 2 ("not a bug", jausMessage.h).
VERSION_3_3 = 2
SUPPORTED_VERSIONS = frozenset({VERSION_3_3})
DEFAULT_PRIORITY = 6

# Data flags (jausMessage.h): single, first, normal, retransmitted, last packet of a large message.
SINGLE_DATA_PACKET = 0
FIRST_DATA_PACKET = 1
NORMAL_DATA_PACKET = 2
RETRANSMITTED_DATA_PACKET = 4
LAST_DATA_PACKET = 8
DATA_FLAGS = frozenset({0, 1, 2, 4, 8})

HEADER_STRUCT = struct.Struct("<HH4s4sHH")

_object_new = object.__new__


def _check_int(name: str, value: object, lo: int, hi: int) -> None:
    if type(value) is not int or not lo <= value <= hi:
        raise EncodeError(f"{name} must be an integer in {lo}..{hi}, got {value!r}")


@dataclass(frozen=True)
class Address:
    """A JAUS address (subsystem, node, component, instance), each one byte (thesis 1.3.3)."""

    subsystem: int = 0
    node: int = 0
    component: int = 0
    instance: int = 0

    def __post_init__(self) -> None:
        for name in ("subsystem", "node", "component", "instance"):
            _check_int(f"address {name}", getattr(self, name), 0, 255)
        # The wire order is instance, component, node, subsystem (table 1-1).
        object.__setattr__(self, "_wire", bytes((self.instance, self.component, self.node, self.subsystem)))

    def __str__(self) -> str:
        return f"{self.subsystem}.{self.node}.{self.component}.{self.instance}"

    def to_wire(self) -> bytes:
        """The 4 header bytes: instance, component, node, subsystem."""
        return self._wire  # type: ignore[attr-defined]

    @classmethod
    def from_wire(cls, raw: bytes) -> Address:
        """Address of 4 header bytes; interned, so decoding does not rebuild the same address."""
        address = _ADDRESS_CACHE.get(raw)
        if address is None:
            address = cls(raw[3], raw[2], raw[1], raw[0])
            if len(_ADDRESS_CACHE) < 4096:
                _ADDRESS_CACHE[bytes(raw)] = address
        return address


_ADDRESS_CACHE: dict[bytes, Address] = {}
NULL_ADDRESS = Address()


@dataclass(frozen=True)
class Header:
    """A decoded (or to-be-encoded) JAUS header, in the names of the issue's JSON form."""

    priority: int = DEFAULT_PRIORITY
    ack_nak: int = 0
    service_connection: bool = False
    experimental: bool = False
    version: int = VERSION_3_3
    command_code: int = 0
    destination: Address = NULL_ADDRESS
    source: Address = NULL_ADDRESS
    data_size: int = 0
    data_flag: int = SINGLE_DATA_PACKET
    sequence_number: int = 0

    FIELDS: ClassVar[tuple[str, ...]] = (
        "priority",
        "ack_nak",
        "service_connection",
        "experimental",
        "version",
        "command_code",
        "destination",
        "source",
        "data_size",
        "data_flag",
        "sequence_number",
    )

    def __post_init__(self) -> None:
        _check_int("priority", self.priority, 0, 15)
        _check_int("ack_nak", self.ack_nak, 0, 3)
        if type(self.service_connection) is not bool or type(self.experimental) is not bool:
            raise EncodeError("service_connection and experimental must be booleans")
        _check_int("version", self.version, 0, 63)
        _check_int("command_code", self.command_code, 0, 0xFFFF)
        if not isinstance(self.destination, Address) or not isinstance(self.source, Address):
            raise EncodeError("destination and source must be Address objects")
        # A reassembled large message may exceed the 12-bit field; pack() checks the wire limit.
        _check_int("data_size", self.data_size, 0, 65536 * MAX_DATA_SIZE)
        if self.data_flag not in DATA_FLAGS or type(self.data_flag) is not int:
            raise EncodeError(f"data_flag must be one of {sorted(DATA_FLAGS)}, got {self.data_flag!r}")
        _check_int("sequence_number", self.sequence_number, 0, 0xFFFF)

    def properties(self) -> int:
        """The 16-bit message properties word (reserved bits 14-15 zero)."""
        return (
            self.priority
            | self.ack_nak << 4
            | int(self.service_connection) << 6
            | int(self.experimental) << 7
            | self.version << 8
        )

    def replace(self, **changes: object) -> Header:
        """A copy with some fields changed (validated)."""
        values = {name: getattr(self, name) for name in self.FIELDS}
        values.update(changes)
        return Header(**values)  # type: ignore[arg-type]

    def pack(self) -> bytes:
        """The 16 header bytes."""
        if self.data_size > 0x0FFF:
            raise EncodeError(f"data size {self.data_size} does not fit the 12-bit data control field")
        return HEADER_STRUCT.pack(
            self.properties(),
            self.command_code,
            self.destination.to_wire(),
            self.source.to_wire(),
            self.data_size | self.data_flag << 12,
            self.sequence_number,
        )


def build_header(
    properties: int,
    command_code: int,
    destination: Address,
    source: Address,
    data_size: int,
    data_flag: int,
    sequence_number: int,
) -> Header:
    """Header from already-valid wire values, without re-validating (the decoder's fast path)."""
    header = _object_new(Header)
    header.__dict__.update(
        priority=properties & 0x0F,
        ack_nak=(properties >> 4) & 0x03,
        service_connection=bool(properties & 0x40),
        experimental=bool(properties & 0x80),
        version=(properties >> 8) & 0x3F,
        command_code=command_code,
        destination=destination,
        source=source,
        data_size=data_size,
        data_flag=data_flag,
        sequence_number=sequence_number,
    )
    return header
