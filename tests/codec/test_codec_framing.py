"""OPC, JUDP and raw UDP framing, large-message split and reassembly (OpenJAUS LargeMessageHandler)."""

from __future__ import annotations

import pytest

import jaus_codec as jc
from jaus_codec import framing

SRC = jc.Address(1, 1, 99, 1)
DST = jc.Address(1, 1, 33, 1)


def test_opc_and_raw_framing() -> None:
    wire = jc.encode(jc.Standby(), destination=DST, source=SRC)
    assert framing.wrap(wire) == b"JAUS01.0" + wire
    assert framing.unwrap(framing.wrap(wire)) == (framing.Framing.OPC, wire)
    assert framing.unwrap(framing.wrap(wire, "raw")) == (framing.Framing.RAW, wire)
    assert framing.UDP_PORT == 3794
    with pytest.raises(jc.FramingError):
        framing.unwrap(b"JAUS01.0")
    with pytest.raises(jc.FramingError):
        framing.unwrap(b"")


def test_judp_framing_as_openjaus_sends_it() -> None:
    # JudpInterface::sendUncompressedMessage: version 1, header number 0, (length << 6 | flags) 0,
    # the message length big-endian, then the message.
    wire = jc.encode(jc.ReportHeartbeatPulse(), destination=DST, source=SRC)
    datagram = framing.wrap(wire, "judp")
    assert datagram == bytes([1, 0, 0, 0, 16]) + wire
    assert framing.unwrap(datagram) == (framing.Framing.JUDP, wire)
    two = datagram + bytes([0, 0, 0, 16]) + wire  # AS5669 allows several messages a datagram
    assert framing.unwrap_all(two) == (framing.Framing.JUDP, [wire, wire])
    with pytest.raises(jc.FramingError):
        framing.unwrap(two)
    for bad in (datagram[:-1], datagram[:4], bytes([1, 0, 1, 0, 16]) + wire, bytes([1, 0, 0, 0, 0])):
        with pytest.raises(jc.FramingError):
            framing.unwrap(bad)


def test_raw_priority_one_is_not_judp() -> None:
    # A raw message of priority 1 also starts with byte 1, but its byte 1 holds version 2.
    wire = jc.encode(jc.Standby(), destination=DST, source=SRC, priority=1)
    assert wire[0] == 1
    assert framing.unwrap(wire) == (framing.Framing.RAW, wire)


def _large(size: int) -> tuple[jc.Header, bytes]:
    data = bytes(i * 7 % 251 for i in range(size))
    return jc.Header(command_code=0xD000, source=SRC, destination=DST), data


def test_split_follows_the_reference() -> None:
    header, data = _large(10000)
    packets = framing.split(header, data)
    heads = [jc.decode_header(p) for p in packets]
    assert [h.data_flag for h in heads] == [1, 2, 8]  # first, normal, last
    assert [h.sequence_number for h in heads] == [0, 1, 2]
    assert [h.data_size for h in heads] == [4080, 4080, 10000 - 8160]
    assert len(framing.split(*_large(4080))) == 1  # up to 4080 bytes: one single packet
    assert [jc.decode_header(p).data_flag for p in framing.split(*_large(8160))] == [1, 8]


def test_reassembly_in_and_out_of_order() -> None:
    header, data = _large(15000)
    packets = framing.split(header, data)
    assert len(packets) == 4
    r = framing.Reassembler()
    assert r.feed(packets[0]) is None
    assert r.feed(packets[2]) is None  # normal packets may come in any order
    assert r.feed(packets[1]) is None
    whole_header, whole = r.feed(packets[3])
    assert whole == data and whole_header.data_flag == 0 and whole_header.data_size == 15000
    assert whole_header.source == SRC and r.pending() == 0 and r.completed == 1
    message = jc.decode_message(whole_header, whole)
    assert isinstance(message, jc.Unknown) and message.data == data


def test_reassembly_drops_broken_sets() -> None:
    header, data = _large(9000)
    first, normal, last = framing.split(header, data)
    r = framing.Reassembler()
    assert r.feed(last) is None and r.dropped == 1  # last without a first packet
    r.feed(first)
    assert r.feed(last) is None and r.dropped == 2  # packet 1 missing: the set is dropped
    assert r.pending() == 0
    bad_first = bytearray(first)
    bad_first[14] = 5  # a first packet must carry sequence number 0
    assert r.feed(bytes(bad_first)) is None and r.dropped == 3
    r.feed(first)
    r.feed(normal)
    assert r.feed(normal) is None and r.dropped == 4  # duplicate normal packet
    retransmitted = bytearray(normal)
    retransmitted[13] = (retransmitted[13] & 0x0F) | 0x40  # data flag 4
    assert r.feed(bytes(retransmitted)) is None
    assert r.feed(last)[1] == data


def test_single_packets_pass_straight_through() -> None:
    wire = jc.encode(jc.ReportComponentStatus(1, 0), source=SRC)
    header, data = framing.Reassembler().feed(wire)
    assert header.data_flag == 0 and jc.decode_message(header, data) == jc.decode(wire)[1]


def test_bounded_memory() -> None:
    r = framing.Reassembler(max_sets=2, max_set_bytes=5000)
    for component in range(3):
        header = jc.Header(command_code=0xD000, source=jc.Address(1, 1, component, 1))
        r.feed(framing.split(header, bytes(9000))[0])
    assert r.pending() == 2 and r.dropped == 1
    header, _data = _large(12000)
    first, normal, *_ = framing.split(header, bytes(12000))
    r.feed(first)
    assert r.feed(normal) is None and r.dropped == 3  # one more set evicted, then 8160 > max_set_bytes


def test_encode_packets_for_large_unknown() -> None:
    packets = framing.encode_packets(jc.Unknown(command_code=0xD000, data=bytes(5000)), source=SRC)
    assert len(packets) == 2
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.Unknown(command_code=0xD000, data=bytes(5000)))
