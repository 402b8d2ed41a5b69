"""Golden byte vectors derived by hand from JAUS RA 3.3 and the OpenJAUS 3.3 sources.

Where each byte comes from is written beside it. References: OpenJAUS libjaus ``headerToBuffer``
(properties little-endian; bits 0-3 priority, 4-5 ack/nak, 6 service connection, 7 experimental,
8-13 version; bytes 4-7 destination instance, component, node, subsystem; 8-11 the source; 12-13
data size | data flag << 12; 14-15 sequence number) and ``jaus<Type>FromDouble`` (scale = (max - min)
/ RANGE, bias = (max + min) / 2 for signed types and min for unsigned; (type)((v - bias) / scale + 0.5)).
"""

from __future__ import annotations

import math
import struct

import pytest

import jaus_codec as jc
from jaus_codec import scaled as sc

PD = jc.Address(subsystem=1, node=1, component=33, instance=1)  # Primitive Driver (component 33)
IPD = jc.Address(subsystem=1, node=1, component=99, instance=1)  # the IPD (component 99)


def test_set_wrench_effort_issue_example() -> None:
    wire = jc.encode(jc.SetWrenchEffort(propulsive_linear_x=33.3), destination=PD, source=IPD)
    expected = bytes.fromhex(
        "0602"  # properties 0x0206: priority 6 (bits 0-3), version 2 (bits 8-13)
        "0504"  # command code 0x0405 Set Wrench Effort, little-endian
        "01210101"  # destination instance 1, component 33 (0x21), node 1, subsystem 1
        "01630101"  # source instance 1, component 99 (0x63), node 1, subsystem 1
        "0400"  # data control: data size 4, data flag 0 (single packet)
        "0000"  # sequence number 0
        "0100"  # presence vector: bit 0 = propulsive linear X (table A-2)
        "9f2a"  # short(33.3 / (200/65534) + 0.5) = short(10911.91) = 10911 = 0x2A9F
    )
    assert wire == expected
    header, message = jc.decode(wire)
    assert header.command_code == 0x0405 and header.destination == PD and header.source == IPD
    assert header.data_size == 4 and header.version == 2 and header.priority == 6
    assert message.presence_vector == 1
    assert message.propulsive_linear_x == pytest.approx(33.3, abs=200 / 65534)
    assert message.propulsive_linear_y is None


def test_header_property_bits() -> None:
    header = jc.Header(
        priority=11,
        ack_nak=3,
        service_connection=True,
        experimental=True,
        command_code=0x4002,
        destination=IPD,
        source=PD,
        data_size=0x123,
        data_flag=8,
        sequence_number=0xBEEF,
    )
    # 0x0B | 3 << 4 | 1 << 6 | 1 << 7 = 0xFB; version 2 in byte 1; 0x123 | 8 << 12 = 0x8123.
    assert header.pack() == bytes.fromhex("fb02024001630101012101012381efbe")


def test_reserved_property_bits_are_ignored_on_decode() -> None:
    wire = bytearray(jc.encode(jc.Standby()))
    wire[1] |= 0xC0  # bits 14-15 of the properties are reserved
    header, message = jc.decode(bytes(wire))
    assert header.version == 2 and isinstance(message, jc.Standby)


@pytest.mark.parametrize(
    ("fn", "value", "lo", "hi", "raw"),
    [
        (sc.short_from_double, 100.0, -100.0, 100.0, 32767),  # 32767.0 + 0.5 truncated
        (sc.short_from_double, -100.0, -100.0, 100.0, -32766),  # -32767 + 0.5 = -32766.5 -> -32766 (C cast)
        (sc.short_from_double, 50.0, -100.0, 100.0, 16384),  # 16383.5 + 0.5 = 16384
        (sc.short_from_double, -50.0, -100.0, 100.0, -16383),  # -16383.5 + 0.5 = -16383.0
        (sc.short_from_double, 250.0, -100.0, 100.0, 32767),  # clamped to max
        (sc.short_from_double, -math.inf, -100.0, 100.0, -32766),  # clamped to min
        (sc.byte_from_double, 50.0, 0.0, 100.0, 128),  # 127.5 + 0.5
        (sc.byte_from_double, 100.0, 0.0, 100.0, 255),
        (sc.byte_from_double, -3.0, 0.0, 100.0, 0),
        (sc.integer_from_double, 90.0, -90.0, 90.0, 2147483647),
        (sc.integer_from_double, -90.0, -90.0, 90.0, -2147483646),
        (sc.unsigned_integer_from_double, 100.0, 0.0, 100.0, 4294967294),  # RANGE is 4294967294
        (sc.unsigned_short_from_double, math.pi, 0.0, math.pi, 65535),  # RANGE is 65535
        (sc.unsigned_short_from_double, 1092.0, 0.0, 1092.0, 65535),
    ],
)
def test_scaled_integer_reference_values(fn, value, lo, hi, raw) -> None:
    assert fn(value, lo, hi) == raw


def _reference_from_double(value: float, lo: float, hi: float, rng: float, signed: bool) -> int:
    """A literal transcription of jausShortFromDouble & co, kept apart from the codec's code."""
    scale_factor = (hi - lo) / rng
    bias = (hi + lo) / 2.0 if signed else lo
    value = min(max(value, lo), hi)
    return math.trunc((value - bias) / scale_factor + 0.5)


@pytest.mark.parametrize(
    ("kind", "lo", "hi"),
    [
        (sc.SHORT, -100.0, 100.0),
        (sc.SHORT, -math.pi, math.pi),
        (sc.BYTE, 0.0, 100.0),
        (sc.INTEGER, -180.0, 180.0),
        (sc.INTEGER, -10000.0, 35000.0),
        (sc.UNSIGNED_INTEGER, 0.0, 100.0),
        (sc.UNSIGNED_SHORT, 0.0, math.pi),
    ],
)
def test_scaled_matches_transcription_on_a_grid(kind, lo, hi) -> None:
    span = hi - lo
    for k in range(-50, 1051):
        value = lo + span * k / 1000.0 + k * 1e-7
        assert sc.from_double(kind, value, lo, hi) == _reference_from_double(
            value, lo, hi, kind.range, kind.signed
        )
        raw = sc.from_double(kind, value, lo, hi)
        scale = span / kind.range
        bias = (hi + lo) / 2.0 if kind.signed else lo
        assert sc.to_double(kind, raw, lo, hi) == raw * scale + bias


def test_report_global_pose_all_fields() -> None:
    stamp = jc.TimeStamp(millisec=250, second=30, minute=15, hour=12, day=3)
    message = jc.ReportGlobalPose(
        latitude_deg=90.0,
        longitude_deg=-180.0,
        elevation_m=35000.0,
        position_rms_m=0.0,
        roll_rad=0.0,
        pitch_rad=math.pi,
        yaw_rad=-math.pi,
        attitude_rms_rad=math.pi,
        time_stamp=stamp,
    )
    data = jc.encode(message)[16:]
    expected = struct.pack(
        "<HiiiIhhhHI",
        0x01FF,  # presence vector: bits 0-8 (OpenJAUS JAUS_POSE_PV_*_BIT)
        2147483647,  # latitude 90 = max of (-90, 90)
        -2147483646,  # longitude -180: -2147483647 + 0.5 truncated toward zero
        2147483647,  # elevation 35000 = max of (-10000, 35000)
        0,  # position rms 0 (unsigned, bias = min)
        0,  # roll 0
        32767,  # pitch pi
        -32766,  # yaw -pi
        65535,  # attitude rms pi of (0, pi), RANGE 65535
        250 | 30 << 10 | 15 << 16 | 12 << 22 | 3 << 27,  # jausTime.h shifts 0, 10, 16, 22, 27
    )
    assert data == expected
    _, decoded = jc.decode(jc.encode(message))
    assert decoded.time_stamp == stamp and decoded.presence_vector == 0x1FF


def test_set_behavior_1_codes_and_floats() -> None:
    message = jc.SetBehavior(behavior=1, parameter_1=7, parameter_5=90.0)
    wire = jc.encode(message)
    assert wire[2:4] == bytes.fromhex("f21f")  # 0x1FF2 = Set Behavior 1 (thesis table 3-1)
    assert wire[16:] == bytes.fromhex(
        "1100"  # presence vector bits 0 and 4: parameter 1 and parameter 5 (table 3-4)
        "07000000"  # parameter 1: unsigned int 7
        "0000b442"  # parameter 5: float32 90.0 = 0x42B40000
    )
    _header, decoded = jc.decode(wire)
    assert isinstance(decoded, jc.SetBehavior) and decoded.behavior == 1
    assert decoded.parameter_1 == 7 and decoded.parameter_5 == 90.0 and decoded.parameter_2 is None
    assert jc.encode(jc.QueryBehavior(behavior=8))[2:4] == bytes.fromhex("f93f")  # 0x3FF9
    assert jc.encode(jc.ReportBehavior(behavior=2))[2:4] == bytes.fromhex("f35f")  # 0x5FF3


def test_aux_actuators_andros_tracks() -> None:
    message = jc.SetAuxiliaryActuators(aux_actuator_5=math.pi / 2, aux_actuator_6=-math.pi / 2)
    data = jc.encode(message)[16:]
    # bits 4 and 5 -> fields 6 and 7 = aux 5 and 6 (table 3-2); pi/2 -> 16383.5 + 0.5 = 16384.
    assert data == struct.pack("<Hhh", 0x30, 16384, -16383)


def test_reserved_presence_bits_kept_on_decode_and_written_back() -> None:
    wire = bytearray(jc.encode(jc.SetWrenchEffort(propulsive_linear_x=10.0)))
    wire[17] |= 0xF0  # bits 12-15 of the Set Wrench Effort presence vector are reserved
    header, message = jc.decode(bytes(wire))
    assert message.presence_vector == 0xF001  # as received
    assert message.present() == ("propulsive_linear_x",)  # reserved bits name no field
    assert jc.pack(header, message) == bytes(wire)


def test_openjaus_all_ones_presence_vector_round_trips() -> None:
    # OpenJAUS initialises presence vectors to JAUS_SHORT_PRESENCE_VECTOR_ALL_ON (0xFFFF): all 12
    # wrench fields follow (6 shorts, 6 bytes), bits 12-15 are reserved. (Non-negative values: a
    # negative scaled value moves one LSB toward zero, as libjaus moves its own.)
    data = b"\xff\xff" + struct.pack("<6h", 1, 2, 3, 0, 5, 32767) + bytes([0, 1, 2, 253, 254, 255])
    wire = jc.Header(command_code=0x0405, data_size=len(data), destination=PD).pack() + data
    header, message = jc.decode(wire)
    assert message.presence_vector == 0xFFFF and len(message.present()) == 12
    assert message.propulsive_rotational_z == pytest.approx(100.0, abs=200 / 65534)
    assert jc.pack(header, message) == wire
    query = jc.Header(command_code=0x2402, data_size=2).pack() + b"\xff\xff"  # Query Global Pose, all on
    header, message = jc.decode(query)
    assert message.presence_vector == 0xFFFF and jc.pack(header, message) == query


def test_core_messages_layouts() -> None:
    assert jc.encode(jc.SetEmergency())[16:] == bytes.fromhex("0100")  # bit 0: transition to emergency
    assert jc.encode(jc.RequestComponentControl(authority_code=5))[16:] == b"\x05"
    assert jc.encode(jc.ConfirmComponentControl(response_code=2))[16:] == b"\x02"
    assert jc.encode(jc.ReportComponentStatus(primary_status_code=1, secondary_status_code=7))[16:] == (
        b"\x01\x07\x00\x00\x00"  # byte primary status, unsigned int secondary
    )
    # Create Service Connection: ushort code, scaled ushort rate (0..1092 Hz), uint presence vector.
    assert jc.encode(
        jc.CreateServiceConnection(command_code=0x4402, periodic_update_rate_hz=1092.0, presence_vector=0x1FF)
    )[16:] == struct.pack("<HHI", 0x4402, 65535, 0x1FF)
    assert jc.encode(jc.ReportComponentControl(1, 2, 3, 4, 200))[16:] == bytes([1, 2, 3, 4, 200])
    for cls in (
        jc.Shutdown,
        jc.Standby,
        jc.Resume,
        jc.Reset,
        jc.QueryComponentStatus,
        jc.QueryHeartbeatPulse,
    ):
        wire = jc.encode(cls())
        assert len(wire) == 16 and wire[12:14] == b"\x00\x00"


@pytest.mark.parametrize(
    ("mutate", "error"),
    [
        (lambda w: w[:10], jc.TruncatedError),
        (lambda w: w[:-1], jc.LengthMismatchError),
        (lambda w: w + b"\x00", jc.LengthMismatchError),
        (lambda w: w[:1] + bytes([1]) + w[2:], jc.UnsupportedVersionError),  # version 1 (RA 3.0/3.1)
        (lambda w: w[:13] + bytes([0x30]) + w[14:], jc.InvalidFieldError),  # data flag 3 is undefined
        (lambda w: w[:13] + bytes([0x10]) + w[14:], jc.FragmentError),  # first packet of a large message
    ],
)
def test_strict_header_errors(mutate, error) -> None:
    wire = jc.encode(jc.SetWrenchEffort(propulsive_linear_x=1.0))
    with pytest.raises(error):
        jc.decode(mutate(wire))


def test_strict_data_errors() -> None:
    header = jc.Header(command_code=0x000F, data_size=1)
    with pytest.raises(jc.InvalidFieldError):
        jc.decode(header.pack() + b"\x03")  # Confirm Component Control response code 3 is undefined
    pv_says_two_fields = jc.Header(command_code=0x0405, data_size=4).pack() + bytes.fromhex("03000000")
    with pytest.raises(jc.DataLengthError):
        jc.decode(pv_says_two_fields)
    with pytest.raises(jc.DataLengthError):
        jc.decode(jc.Header(command_code=0x0001, data_size=0).pack())


def test_unknown_code_keeps_its_bytes() -> None:
    wire = jc.Header(command_code=0xD000, data_size=3, source=PD).pack() + b"abc"
    header, message = jc.decode(wire)
    assert isinstance(message, jc.Unknown) and message.data == b"abc" and message.command_code == 0xD000
    assert jc.pack(header, message) == wire


def test_encode_validates() -> None:
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.SetWrenchEffort(propulsive_linear_x=math.nan))
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.SetWrenchEffort(presence_vector=1))  # field 1 flagged present but None
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.SetWrenchEffort(presence_vector=0x10000))  # wider than the unsigned short
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.ConfirmComponentControl(response_code=9))
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.SetBehavior(behavior=9))
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.SetComponentAuthority(authority_code=300))
    with pytest.raises(jc.EncodeError):
        jc.encode(jc.SetWrenchEffort(propulsive_linear_x="fast"))
    with pytest.raises(jc.EncodeError):
        jc.Address(256, 0, 0, 0)


def test_pack_checks_header_against_message() -> None:
    assert jc.pack(jc.Header(command_code=0x0003), jc.Standby()) == jc.encode(jc.Standby())
    with pytest.raises(jc.EncodeError):
        jc.pack(jc.Header(command_code=0x0004), jc.Standby())
    with pytest.raises(jc.EncodeError):
        jc.pack(jc.Header(data_size=5), jc.Standby())


def test_reply_addressed_back_to_the_source() -> None:
    request, _ = jc.decode(
        jc.encode(jc.QueryComponentStatus(), destination=IPD, source=PD, sequence_number=4)
    )
    reply = jc.encode(jc.ReportComponentStatus(1, 0), destination=request.source, source=request.destination)
    header, message = jc.decode(reply)
    assert header.destination == PD and header.source == IPD and message.primary_status_code == 1
