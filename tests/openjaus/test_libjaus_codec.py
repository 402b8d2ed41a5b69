"""jaus_codec against the reference: libjaus (OpenJAUS 3.3, through ctypes) decodes our bytes into its
C structs and re-encodes them to the same bytes, so the layouts agree field by field."""

from __future__ import annotations

import struct

import pytest

import jaus_codec as jc
from jaus_codec import dynamic as dyn

NM = jc.Address(2, 1, 1, 1)
IPD_NM = jc.Address(1, 1, 1, 1)
NODE = dyn.NodeConfiguration(1, tuple(dyn.ComponentInstance(c, 1) for c in (33, 38, 99)))

MESSAGES = [
    jc.QueryIdentification(query_type=dyn.IDENTIFY_SUBSYSTEM),
    jc.QueryIdentification(query_type=dyn.IDENTIFY_COMPONENT),
    jc.ReportIdentification(query_type=2, authority=0, type=10001, identification="Andros"),
    jc.ReportIdentification(query_type=4, authority=5, type=0, identification="x" * 79),
    jc.QueryConfiguration(query_field=dyn.CONFIGURATION_SUBSYSTEM),
    jc.ReportConfiguration(nodes=(NODE,)),
    jc.ReportConfiguration(nodes=()),
    jc.ReportConfiguration(nodes=(NODE, dyn.NodeConfiguration(2, ()))),
    jc.QueryServices(),
    jc.ReportServices(
        services=(
            dyn.Service(0, (dyn.ServiceMessage(0x0001, 0),), (dyn.ServiceMessage(0x4002, 0),)),
            dyn.Service(33, (dyn.ServiceMessage(0x0405, 0x21),), (dyn.ServiceMessage(0x4405, 0x21),)),
        )
    ),
    jc.CreateEvent(presence_vector=0x80, report_message_code=0x4B01, event_type=1, query_message=b"\x03"),
    jc.CreateEvent(
        report_message_code=0x4402,
        event_type=0,
        event_boundary=6,
        limit_data_field=1,
        lower_limit=dyn.EventLimit(1, struct.pack("<h", 300)),
        requested_update_rate_hz=1092.0,
        query_message=b"\xff\x01",
    ),
    jc.ConfirmEventRequest(message_code=0x4B01, event_id=3, response_code=0),
    jc.ConfirmEventRequest(
        presence_vector=0xFF, message_code=0x4B01, event_id=0, confirmed_update_rate_hz=0.0
    ),
    jc.CancelEvent(message_code=0x2B01, event_id=4),
    jc.Event(
        event_id=2, report_message_code=0x4B01, event_sequence_number=7, report_data=b"\x01\x01\x01\x63\x01"
    ),
    jc.ReportHeartbeatPulse(),
    jc.QueryHeartbeatPulse(),
    jc.ReportComponentStatus(primary_status_code=1, secondary_status_code=2),
    jc.ConfirmComponentControl(response_code=0),
    jc.ConfirmServiceConnection(
        command_code=0x4402, instance_id=1, confirmed_periodic_update_rate_hz=5.0, response_code=0
    ),
    jc.ReportGlobalPose(pitch_rad=0.5, yaw_rad=1.0, attitude_rms_rad=0.0174),
    jc.SetWrenchEffort(
        presence_vector=0xFFFF,
        **{
            f"propulsive_{a}": 10.0
            for a in ("linear_x", "linear_y", "linear_z", "rotational_x", "rotational_y", "rotational_z")
        },
        **{
            f"resistive_{a}": 50.0
            for a in ("linear_x", "linear_y", "linear_z", "rotational_x", "rotational_y", "rotational_z")
        },
    ),
    jc.QueryGlobalPose(presence_vector=0xFFFF),
]


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: type(m).__name__)
def test_libjaus_decodes_and_reencodes_our_bytes(libjaus, message: jc.Message) -> None:
    wire = jc.encode(message, destination=IPD_NM, source=NM, sequence_number=17)
    assert libjaus.typed(message.command_code_of())
    assert libjaus.round_trip(wire) == wire


def test_libjaus_refuses_what_our_decoder_refuses(libjaus) -> None:
    # A Report Configuration whose counts promise more than the data holds.
    wire = jc.Header(command_code=0x4B01, data_size=3).pack() + bytes([1, 1, 4])
    with pytest.raises(jc.DataLengthError):
        jc.decode(wire)
    assert libjaus.round_trip(wire) is None
