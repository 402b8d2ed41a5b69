"""UDP transport framing (port 3794) and large-message split/reassembly.

Three framings on the same port, told apart by their first bytes:

* OPC (OpenJAUS ``JausOpcUdpInterface``): the 8 ASCII bytes ``JAUS01.0``, then one JAUS message;
* JUDP (AS5669, OpenJAUS ``JudpInterface``): a version byte 1, then per message a 4-byte header
  (byte header number, byte ``length << 6 | flags`` for header compression, big-endian unsigned
  short message length), then the message. OpenJAUS sends one uncompressed message per datagram
  (header number 0, flags 0) and cannot receive compressed ones; the same holds here;
* raw: the JAUS message alone.

A raw message cannot begin with ``JAUS`` (its version bits would be 1) nor with ``01 00`` (byte 1
holds its version, 2): so the prefix decides, and nothing is guessed. Large messages follow OpenJAUS
``LargeMessageHandler.c``: data over 4080 bytes is sent as packets of 4080 bytes (the last one the
rest), sequence numbers 0, 1, 2, ..., data flag 1 (first), 2 (normal) and 8 (last); the receiver keys a
set by command code and source, restarts it on a first packet, drops duplicates of normal packets,
replaces retransmitted ones (flag 4), and on the last packet joins packets 0..last in order, or drops
the whole set if one is missing.
"""

from __future__ import annotations

import enum
from collections import OrderedDict

from jaus_codec.codec import decode_header, encode_data
from jaus_codec.errors import EncodeError, FramingError
from jaus_codec.header import (
    FIRST_DATA_PACKET,
    HEADER_SIZE,
    LAST_DATA_PACKET,
    MAX_DATA_SIZE,
    NORMAL_DATA_PACKET,
    NULL_ADDRESS,
    RETRANSMITTED_DATA_PACKET,
    SINGLE_DATA_PACKET,
    Address,
    Header,
)
from jaus_codec.messages import Message

UDP_PORT = 3794
OPC_PREFIX = b"JAUS01.0"
JUDP_VERSION = 1  # JudpInterface.h JUDP_VERSION_NUMBER, per AS5669 v1.0
JUDP_MESSAGE_HEADER_SIZE = 4  # JUDP_PER_MESSAGE_HEADER_SIZE_BYTES
MAX_SEQUENCE_NUMBER = 0xFFFF
#: JAUS multicast group of OpenJAUS subsystem interfaces (OPC and JUDP, AS5669), on UDP_PORT.
MULTICAST_GROUP = "224.1.0.1"


class Framing(enum.StrEnum):
    """How a datagram carries its message."""

    OPC = "opc"
    JUDP = "judp"
    RAW = "raw"


def unwrap_all(datagram: bytes) -> tuple[Framing, list[bytes]]:
    """``(framing, messages)`` of a UDP datagram: one message for OPC and raw, one or more for JUDP.

    Raises :class:`FramingError` for an empty datagram or payload, a JUDP per-message header whose
    length disagrees with the bytes present, or a header-compressed JUDP message.
    """
    datagram = bytes(datagram)
    if datagram[:8] == OPC_PREFIX:
        if len(datagram) == len(OPC_PREFIX):
            raise FramingError("OPC datagram with no message after JAUS01.0")
        return Framing.OPC, [datagram[8:]]
    if not datagram:
        raise FramingError("empty datagram")
    if datagram[0] == JUDP_VERSION and len(datagram) > 1 and datagram[1] & 0x3F != 2:
        messages = []
        offset = 1
        while offset < len(datagram):
            if offset + JUDP_MESSAGE_HEADER_SIZE > len(datagram):
                raise FramingError("JUDP datagram ends inside a per-message header")
            number, flags = datagram[offset], datagram[offset + 1] & 0x03
            length = datagram[offset + 2] << 8 | datagram[offset + 3]  # big-endian, unlike JAUS
            if number or flags:
                raise FramingError("JUDP header compression is not supported (nor by OpenJAUS 3.3)")
            start = offset + JUDP_MESSAGE_HEADER_SIZE
            if length == 0 or start + length > len(datagram):
                raise FramingError(f"JUDP message length {length} but {len(datagram) - start} bytes follow")
            messages.append(datagram[start : start + length])
            offset = start + length
        if not messages:
            raise FramingError("JUDP datagram with no message")
        return Framing.JUDP, messages
    return Framing.RAW, [datagram]


def unwrap(datagram: bytes) -> tuple[Framing, bytes]:
    """``(framing, message bytes)`` of a datagram carrying one message (see :func:`unwrap_all`)."""
    framing, messages = unwrap_all(datagram)
    if len(messages) != 1:
        raise FramingError(f"{len(messages)} messages in one JUDP datagram; use unwrap_all")
    return framing, messages[0]


def wrap(message: bytes, framing: Framing | str = Framing.OPC) -> bytes:
    """The datagram carrying ``message`` in ``framing`` (JUDP: uncompressed, as OpenJAUS sends)."""
    framing = Framing(framing)
    message = bytes(message)
    if framing is Framing.OPC:
        return OPC_PREFIX + message
    if framing is Framing.JUDP:
        if len(message) > 0xFFFF:
            raise EncodeError(f"{len(message)} bytes do not fit a JUDP message length")
        return bytes((JUDP_VERSION, 0, 0, len(message) >> 8, len(message) & 0xFF)) + message
    return message


def split(header: Header, data: bytes) -> list[bytes]:
    """The packets (whole JAUS messages) that carry ``data`` under ``header``.

    Data of at most 4080 bytes is one single packet with the header's sequence number; more is split
    as OpenJAUS ``lmHandlerSendLargeMessage`` does.
    """
    data = bytes(data)
    base = header.replace(data_size=0, data_flag=SINGLE_DATA_PACKET)
    if len(data) <= MAX_DATA_SIZE:
        return [base.replace(data_size=len(data)).pack() + data]
    count = -(-len(data) // MAX_DATA_SIZE)
    if count > MAX_SEQUENCE_NUMBER + 1:
        raise EncodeError(f"{len(data)} bytes need {count} packets, more than 65536 sequence numbers")
    packets = []
    for seq in range(count):
        chunk = data[seq * MAX_DATA_SIZE : (seq + 1) * MAX_DATA_SIZE]
        flag = FIRST_DATA_PACKET if seq == 0 else LAST_DATA_PACKET if seq == count - 1 else NORMAL_DATA_PACKET
        packets.append(base.replace(data_size=len(chunk), data_flag=flag, sequence_number=seq).pack() + chunk)
    return packets


def encode_packets(
    message: Message,
    *,
    destination: Address = NULL_ADDRESS,
    source: Address = NULL_ADDRESS,
    priority: int = 6,
    sequence_number: int = 0,
) -> list[bytes]:
    """Like :func:`jaus_codec.encode`, but splits data over 4080 bytes into packets."""
    header = Header(
        priority=priority,
        command_code=message.command_code_of(),
        destination=destination,
        source=source,
        sequence_number=sequence_number,
    )
    return split(header, encode_data(message))


class Reassembler:
    """Joins the packets of large messages, per source and command code (OpenJAUS rules).

    ``feed(packet)`` returns ``(header, data)`` once a message is whole (at once for a single packet);
    the header then has data flag 0 and the total data size. Bad packets raise ``DecodeError``; packets
    that break the sequence rules are dropped and counted in ``dropped``. Memory is bounded: at most
    ``max_sets`` sets in progress (the oldest is dropped) of at most ``max_set_bytes`` each.
    """

    def __init__(self, *, max_sets: int = 64, max_set_bytes: int = 1 << 20) -> None:
        self.max_sets = max_sets
        self.max_set_bytes = max_set_bytes
        self.dropped = 0
        self.completed = 0
        self._sets: OrderedDict[tuple[int, Address], dict[int, bytes]] = OrderedDict()
        self._sizes: dict[tuple[int, Address], int] = {}

    def pending(self) -> int:
        """Number of sets in progress."""
        return len(self._sets)

    def _drop_set(self, key: tuple[int, Address]) -> None:
        self._sets.pop(key, None)
        self._sizes.pop(key, None)

    def feed(self, packet: bytes) -> tuple[Header, bytes] | None:
        header = decode_header(packet)
        data = bytes(packet[HEADER_SIZE:])
        flag = header.data_flag
        if flag == SINGLE_DATA_PACKET:
            self.completed += 1
            return header, data
        key = (header.command_code, header.source)
        seq = header.sequence_number
        if flag == FIRST_DATA_PACKET:
            if seq != 0:
                self.dropped += 1
                return None
            self._drop_set(key)
            while len(self._sets) >= self.max_sets:
                oldest = next(iter(self._sets))
                self._drop_set(oldest)
                self.dropped += 1
            self._sets[key] = {0: data}
            self._sizes[key] = len(data)
            return None
        packets = self._sets.get(key)
        if packets is None:
            self.dropped += 1
            return None
        if flag == NORMAL_DATA_PACKET and seq in packets:
            self.dropped += 1
            return None
        if flag in (NORMAL_DATA_PACKET, RETRANSMITTED_DATA_PACKET, LAST_DATA_PACKET):
            self._sizes[key] += len(data) - len(packets.get(seq, b""))
            packets[seq] = data
            if self._sizes[key] > self.max_set_bytes:
                self._drop_set(key)
                self.dropped += 1
                return None
        if flag != LAST_DATA_PACKET:
            return None
        self._drop_set(key)
        if any(n not in packets for n in range(seq + 1)):
            self.dropped += 1
            return None
        joined = b"".join(packets[n] for n in range(seq + 1))
        self.completed += 1
        return header.replace(data_flag=SINGLE_DATA_PACKET, data_size=len(joined)), joined
