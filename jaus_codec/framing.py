"""UDP transport framing (port 3794) and large-message split/reassembly.

Two framings on the same port: OpenJAUS's OPC form (``JausOpcUdpInterface``: the 8 ASCII bytes
``JAUS01.0`` then one JAUS message) and raw JAUS messages. Large messages follow OpenJAUS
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
MAX_SEQUENCE_NUMBER = 0xFFFF


class Framing(enum.StrEnum):
    """How a datagram carries its message."""

    OPC = "opc"
    RAW = "raw"


def unwrap(datagram: bytes) -> tuple[Framing, bytes]:
    """``(framing, message bytes)`` of a UDP datagram. A raw message cannot start with ``JAUS``
    (its properties would say version 1), so the prefix tells the two apart."""
    if datagram[:8] == OPC_PREFIX:
        if len(datagram) == len(OPC_PREFIX):
            raise FramingError("OPC datagram with no message after JAUS01.0")
        return Framing.OPC, bytes(datagram[8:])
    if not datagram:
        raise FramingError("empty datagram")
    return Framing.RAW, bytes(datagram)


def wrap(message: bytes, framing: Framing | str = Framing.OPC) -> bytes:
    """The datagram carrying ``message`` in ``framing``."""
    framing = Framing(framing)
    return OPC_PREFIX + bytes(message) if framing is Framing.OPC else bytes(message)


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
