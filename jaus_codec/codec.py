"""encode / decode: a message with its header to bytes and back.

Design: a message object holds only its data fields; the header travels beside it. ``decode(bytes)``
returns ``(Header, message)``; ``encode(message, destination=..., source=..., ...)`` builds the header
(command code and data size computed); ``pack(header, message)`` encodes under a given header, which
is how a reply is addressed back: ``encode(reply, destination=request.source, source=request.destination)``.
"""

from __future__ import annotations

from jaus_codec.errors import (
    EncodeError,
    FragmentError,
    InvalidFieldError,
    LengthMismatchError,
    TruncatedError,
    UnsupportedVersionError,
)
from jaus_codec.header import (
    DATA_FLAGS,
    DEFAULT_PRIORITY,
    HEADER_SIZE,
    HEADER_STRUCT,
    MAX_DATA_SIZE,
    NULL_ADDRESS,
    SINGLE_DATA_PACKET,
    SUPPORTED_VERSIONS,
    VERSION_3_3,
    Address,
    Header,
    build_header,
)
from jaus_codec.messages import REGISTRY, Message, Unknown

_unpack_header = HEADER_STRUCT.unpack_from
_pack_header = HEADER_STRUCT.pack
_address_cache_get = Address.from_wire


def decode_header(data: bytes) -> Header:
    """The header of a JAUS message, checked against the buffer's length."""
    if len(data) < HEADER_SIZE:
        raise TruncatedError(f"{len(data)} bytes: a JAUS header needs {HEADER_SIZE}")
    props, code, dst, src, control, seq = _unpack_header(data)
    version = (props >> 8) & 0x3F
    if version not in SUPPORTED_VERSIONS:
        raise UnsupportedVersionError(f"message version {version}: only 2 (RA 3.2/3.3) is supported")
    size = control & 0x0FFF
    if size != len(data) - HEADER_SIZE:
        raise LengthMismatchError(f"header data size {size} but {len(data) - HEADER_SIZE} data bytes follow")
    flag = control >> 12
    if flag not in DATA_FLAGS:
        raise InvalidFieldError(f"undefined data flag {flag}")
    return build_header(props, code, _address_cache_get(dst), _address_cache_get(src), size, flag, seq)


def decode_message(header: Header, data: bytes, offset: int = 0) -> Message:
    """The message of ``data[offset:]`` under ``header`` (e.g. a reassembled large message)."""
    entry = REGISTRY.get(header.command_code)
    if entry is None:
        return Unknown.from_data(data, header.command_code, offset)
    cls, extra = entry
    message = cls.from_data(data, header.command_code, offset)
    if extra:
        message.__dict__.update(extra)
    return message


def decode(data: bytes) -> tuple[Header, Message]:
    """One whole JAUS message (no transport prefix) -> ``(Header, message)``.

    Raises only subclasses of :class:`~jaus_codec.errors.DecodeError`; a packet of a large message
    raises :class:`FragmentError` (feed those to ``framing.Reassembler``).
    """
    header = decode_header(data)
    if header.data_flag != SINGLE_DATA_PACKET:
        raise FragmentError(f"data flag {header.data_flag}: a packet of a large message")
    return header, decode_message(header, data, HEADER_SIZE)


def encode_data(message: Message) -> bytes:
    """Only the data buffer of ``message``."""
    if not isinstance(message, Message):
        raise EncodeError(f"not a JAUS message: {type(message).__name__}")
    return message.pack_data()


def pack(header: Header, message: Message) -> bytes:
    """Encode ``message`` under ``header``; its command code and data size must agree (or be 0)."""
    data = encode_data(message)
    code = message.command_code_of()
    if header.command_code not in (0, code):
        raise EncodeError(f"header command code 0x{header.command_code:04X} but message is 0x{code:04X}")
    if header.data_size not in (0, len(data)):
        raise EncodeError(f"header data size {header.data_size} but data is {len(data)} bytes")
    if header.version not in SUPPORTED_VERSIONS:
        raise EncodeError(f"version {header.version}: only 2 (RA 3.2/3.3) is supported")
    if len(data) > MAX_DATA_SIZE:
        raise EncodeError(f"{len(data)} data bytes exceed {MAX_DATA_SIZE}: use framing.split")
    return (
        _pack_header(
            header.properties(),
            code,
            header.destination.to_wire(),
            header.source.to_wire(),
            len(data) | header.data_flag << 12,
            header.sequence_number,
        )
        + data
    )


def encode(
    message: Message,
    *,
    destination: Address = NULL_ADDRESS,
    source: Address = NULL_ADDRESS,
    priority: int = DEFAULT_PRIORITY,
    ack_nak: int = 0,
    service_connection: bool = False,
    experimental: bool = False,
    sequence_number: int = 0,
) -> bytes:
    """One whole JAUS message (version 2, single packet) for ``message``."""
    data = encode_data(message)
    code = message.command_code_of()
    if len(data) > MAX_DATA_SIZE:
        raise EncodeError(f"{len(data)} data bytes exceed {MAX_DATA_SIZE}: use framing.split")
    if type(priority) is not int or not 0 <= priority <= 15:
        raise EncodeError(f"priority must be 0..15, got {priority!r}")
    if type(ack_nak) is not int or not 0 <= ack_nak <= 3:
        raise EncodeError(f"ack_nak must be 0..3, got {ack_nak!r}")
    if type(sequence_number) is not int or not 0 <= sequence_number <= 0xFFFF:
        raise EncodeError(f"sequence_number must be 0..65535, got {sequence_number!r}")
    if not isinstance(destination, Address) or not isinstance(source, Address):
        raise EncodeError("destination and source must be Address objects")
    props = (
        priority | ack_nak << 4 | bool(service_connection) << 6 | bool(experimental) << 7 | VERSION_3_3 << 8
    )
    return (
        _pack_header(props, code, destination.to_wire(), source.to_wire(), len(data), sequence_number) + data
    )
