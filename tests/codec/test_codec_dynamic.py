"""Golden bytes of the dynamic-configuration and event messages, from the OpenJAUS 3.3 C layouts.

Each expected buffer is written field by field from the ``dataToBuffer`` function of the libjaus file
named in the test (``libjaus/src/message/...``); multi-byte fields are little-endian (jausTypes).
"""

from __future__ import annotations

import struct

import pytest

import jaus_codec as jc
from jaus_codec import dynamic as dyn

NM = jc.Address(2, 1, 1, 1)  # an OpenJAUS node manager (component 1) on subsystem 2
IPD_NM = jc.Address(1, 1, 1, 1)


def _data(message: jc.Message) -> bytes:
    return jc.encode(message)[16:]


def test_query_identification_layout() -> None:
    # queryIdentificationMessage.c: one byte query field (JAUS_QUERY_FIELD_SS_IDENTITY = 2).
    wire = jc.encode(jc.QueryIdentification(query_type=dyn.IDENTIFY_SUBSYSTEM), destination=IPD_NM, source=NM)
    assert wire == bytes.fromhex("0602002b01010101010101020100000002")
    assert jc.decode(wire)[1] == jc.QueryIdentification(query_type=2)


def test_report_identification_layout() -> None:
    # reportIdentificationMessage.c: byte queryType, byte authority, ushort type, then the string
    # copied and zero-filled to JAUS_IDENTIFICATION_LENGTH_BYTES (80): 84 data bytes always.
    message = jc.ReportIdentification(query_type=2, authority=0, type=10001, identification="Andros")
    data = _data(message)
    assert data == bytes([2, 0]) + struct.pack("<H", 10001) + b"Andros" + bytes(74)
    assert len(data) == 84
    assert jc.decode(jc.encode(message))[1] == message
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.ReportIdentification(identification="x" * 80))  # OpenJAUS keeps 79 + NUL
    # A shorter, variable-length string (another implementation) decodes too.
    short = jc.Header(command_code=0x4B00, data_size=7).pack() + bytes([4, 0, 0, 0]) + b"OCU"
    assert jc.decode(short)[1].identification == "OCU"


def test_query_configuration_and_services_layout() -> None:
    # queryConfigurationMessage.c: one byte query field (JAUS_NODE_CONFIGURATION = 3);
    # queryServicesMessage.c: no data.
    assert _data(jc.QueryConfiguration(query_field=dyn.CONFIGURATION_NODE)) == b"\x03"
    assert (
        jc.encode(jc.QueryServices())[2:4] == bytes.fromhex("032b")
        and len(jc.encode(jc.QueryServices())) == 16
    )


def test_report_configuration_layout() -> None:
    # reportConfigurationMessage.c: byte node count; per node byte id, byte component count, then
    # byte component id and byte instance id per component.
    node = dyn.NodeConfiguration(
        1,
        (
            dyn.ComponentInstance(1, 1),
            dyn.ComponentInstance(33, 1),
            dyn.ComponentInstance(38, 1),
            dyn.ComponentInstance(99, 1),
        ),
    )
    data = _data(jc.ReportConfiguration(nodes=(node,)))
    assert data == bytes([1, 1, 4, 1, 1, 33, 1, 38, 1, 99, 1])
    assert jc.decode(jc.encode(jc.ReportConfiguration(nodes=(node,))))[1].nodes == (node,)
    assert _data(jc.ReportConfiguration()) == b"\x00"  # the "going offline" report: no nodes
    truncated = jc.Header(command_code=0x4B01, data_size=3).pack() + bytes([1, 1, 4])
    with pytest.raises(jc.DataLengthError):
        jc.decode(truncated)


def test_report_services_layout() -> None:
    # reportServicesMessage.c: byte service count; per service ushort type, byte input count, per
    # input ushort code + uint presence vector, byte output count, per output the same.
    service = dyn.Service(
        33,
        inputs=(dyn.ServiceMessage(0x0405, 0xFFF),),
        outputs=(dyn.ServiceMessage(0x4405, 0x21), dyn.ServiceMessage(0x4002, 0)),
    )
    data = _data(jc.ReportServices(services=(service,)))
    assert data == (
        b"\x01"
        + struct.pack("<H", 33)
        + b"\x01"
        + struct.pack("<HI", 0x0405, 0xFFF)
        + b"\x02"
        + struct.pack("<HIHI", 0x4405, 0x21, 0x4002, 0)
    )
    assert jc.decode(jc.encode(jc.ReportServices(services=(service,))))[1].services == (service,)


def test_create_event_as_the_node_manager_sends_it() -> None:
    # NodeManagerComponent::sendQueryNodeConfiguration(address, true): presence vector 0 with
    # CREATE_EVENT_PV_QUERY_MESSAGE_BIT (7) set, request id 0, report code 0x4B01, event type
    # EVENT_EVERY_CHANGE_TYPE (1), then (createEventMessage.c) uint query size and the query's data.
    data = bytes([0x80, 0]) + struct.pack("<HB", 0x4B01, 1) + struct.pack("<I", 1) + b"\x03"
    wire = jc.Header(command_code=0x01F0, data_size=len(data), destination=IPD_NM, source=NM).pack() + data
    header, message = jc.decode(wire)
    assert message == jc.CreateEvent(
        presence_vector=0x80, request_id=0, report_message_code=0x4B01, event_type=1, query_message=b"\x03"
    )
    assert jc.pack(header, message) == wire


def test_create_event_every_optional_field() -> None:
    limit = dyn.EventLimit(1, struct.pack("<h", -5))  # EVENT_LIMIT_SHORT_TYPE
    message = jc.CreateEvent(
        request_id=7,
        report_message_code=0x4402,
        event_type=0,
        event_boundary=9,
        limit_data_field=2,
        lower_limit=limit,
        upper_limit=dyn.EventLimit(9, b"\x01\x02\x03"),  # RGB
        state_limit=dyn.EventLimit(0, b"\x04"),
        requested_minimum_rate_hz=1092.0,
        requested_update_rate_hz=0.0,
        query_message=b"\xff\x01",
    )
    data = _data(message)
    assert data == (
        bytes([0xFF, 7])
        + struct.pack("<HB", 0x4402, 0)
        + bytes([9, 2])
        + b"\x01"
        + struct.pack("<h", -5)
        + b"\x09\x01\x02\x03"
        + b"\x00\x04"
        + struct.pack("<HH", 65535, 0)
        + struct.pack("<I", 2)
        + b"\xff\x01"
    )
    assert jc.decode(jc.encode(message))[1] == jc.CreateEvent(**{**message.__dict__, "presence_vector": 0xFF})
    bad_limit = jc.Header(command_code=0x01F0, data_size=7).pack() + bytes([0x04, 0, 2, 0x44, 0, 10, 0])
    with pytest.raises(jc.InvalidFieldError):
        jc.decode(bad_limit)  # limit data type 10 is undefined


def test_confirm_event_request_layout() -> None:
    # confirmEventRequestMessage.c: byte pv, byte request id, ushort message code, byte event id,
    # [bit 0: scaled ushort rate 0..1092], byte response code. OpenJAUS's default pv is 0xFF.
    message = jc.ConfirmEventRequest(request_id=0, message_code=0x4B01, event_id=3, response_code=0)
    assert _data(message) == bytes([0, 0]) + struct.pack("<HB", 0x4B01, 3) + b"\x00"
    openjaus = bytes([0xFF, 0]) + struct.pack("<HBHB", 0x4B01, 0, 0, 0)  # rate 0 Hz present
    wire = jc.Header(command_code=0x01F3, data_size=len(openjaus)).pack() + openjaus
    header, decoded = jc.decode(wire)
    assert decoded.presence_vector == 0xFF and decoded.confirmed_update_rate_hz == 0.0
    assert jc.pack(header, decoded) == wire


def test_cancel_event_and_event_layouts() -> None:
    # cancelEventMessage.c: byte pv, byte request id, [bit 0 ushort message code], [bit 1 byte event id].
    assert _data(jc.CancelEvent(message_code=0x2B01, event_id=4)) == bytes([3, 0, 0x01, 0x2B, 4])
    assert _data(jc.CancelEvent(event_id=4)) == bytes([2, 0, 4])
    # eventMessage.c: byte event id, ushort report code, byte event sequence number, uint size, data.
    report = _data(jc.ReportConfiguration(nodes=(dyn.NodeConfiguration(1, (dyn.ComponentInstance(99, 1),)),)))
    event = jc.Event(event_id=4, report_message_code=0x4B01, event_sequence_number=2, report_data=report)
    assert _data(event) == bytes([4, 0x01, 0x4B, 2]) + struct.pack("<I", len(report)) + report
    assert jc.decode(jc.encode(event))[1] == event


def test_json_form_of_structured_messages_is_lossless() -> None:
    node = dyn.NodeConfiguration(1, (dyn.ComponentInstance(33, 1),))
    for message in (
        jc.ReportConfiguration(nodes=(node,)),
        jc.ReportServices(services=(dyn.Service(0, (dyn.ServiceMessage(1, 0),), ()),)),
        jc.CreateEvent(
            report_message_code=0x4B01, query_message=b"\x03", lower_limit=dyn.EventLimit(0, b"\x01")
        ),
        jc.Event(event_id=1, report_message_code=0x4B01, report_data=b"\x00"),
        jc.ReportIdentification(identification="IPD"),
    ):
        wire = jc.encode(message)
        header, decoded = jc.decode(wire)
        back_header, back = jc.from_json(jc.to_json(header, decoded))
        assert jc.pack(back_header, back) == wire
