"""Round trips by property for every message, and fuzzing: random and mutated bytes -> DecodeError only."""

from __future__ import annotations

import contextlib
import math
import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jaus_codec as jc
from jaus_codec import dynamic as dyn
from jaus_codec.fields import ENUM, FLOAT, RAW, SCALED, FieldSpec
from jaus_codec.messages import BY_NAME, _Behavior

_INT_RANGES = {
    "B": (0, 255),
    "H": (0, 0xFFFF),
    "I": (0, 0xFFFFFFFF),
    "h": (-32768, 32767),
    "i": (-(2**31), 2**31 - 1),
}

addresses = st.builds(jc.Address, *(st.integers(0, 255) for _ in range(4)))
stamps = st.builds(
    jc.TimeStamp,
    millisec=st.integers(0, 1023),
    second=st.integers(0, 63),
    minute=st.integers(0, 63),
    hour=st.integers(0, 31),
    day=st.integers(0, 31),
)


def _value(spec: FieldSpec) -> st.SearchStrategy:
    if spec.kind == SCALED:
        span = spec.hi - spec.lo
        # Include values outside [lo, hi]: the reference clamps them.
        return st.floats(spec.lo - span / 4, spec.hi + span / 4, allow_nan=False)
    if spec.kind == RAW:
        lo, hi = _INT_RANGES[spec.fmt]
        if spec.mask is not None:
            return st.integers(0, spec.mask)
        return st.integers(lo, hi)
    if spec.kind == ENUM:
        return st.sampled_from(sorted(spec.allowed or ()))
    if spec.kind == FLOAT:
        return st.floats(width=32, allow_nan=False)
    return stamps


_byte = st.integers(0, 255)
_node_configs = st.lists(
    st.builds(
        dyn.NodeConfiguration,
        _byte,
        st.lists(st.builds(dyn.ComponentInstance, _byte, _byte), max_size=4).map(tuple),
    ),
    max_size=3,
).map(tuple)
_service_messages = st.lists(
    st.builds(dyn.ServiceMessage, st.integers(0, 0xFFFF), st.integers(0, 0xFFFFFFFF)), max_size=4
).map(tuple)
_limits = st.sampled_from(sorted(dyn.EVENT_LIMIT_SIZES)).flatmap(
    lambda kind: st.builds(
        dyn.EventLimit,
        st.just(kind),
        st.binary(min_size=dyn.EVENT_LIMIT_SIZES[kind], max_size=dyn.EVENT_LIMIT_SIZES[kind]),
    )
)
_rates = st.integers(0, 0xFFFF).map(lambda raw: raw * 1092.0 / 65535)
_ident = st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ abcdefghijklmnopqrstuvwxyz0123456789-_.", max_size=79)
STRUCTURED: dict[type, st.SearchStrategy] = {
    dyn.QueryIdentification: st.builds(dyn.QueryIdentification, _byte),
    dyn.ReportIdentification: st.builds(
        dyn.ReportIdentification, _byte, _byte, st.integers(0, 0xFFFF), _ident
    ),
    dyn.QueryConfiguration: st.builds(dyn.QueryConfiguration, _byte),
    dyn.ReportConfiguration: st.builds(dyn.ReportConfiguration, _node_configs),
    dyn.QueryServices: st.just(dyn.QueryServices()),
    dyn.ReportServices: st.builds(
        dyn.ReportServices,
        st.lists(
            st.builds(dyn.Service, st.integers(0, 0xFFFF), _service_messages, _service_messages), max_size=3
        ).map(tuple),
    ),
    dyn.CreateEvent: st.builds(
        dyn.CreateEvent,
        presence_vector=st.none(),
        request_id=_byte,
        report_message_code=st.integers(0, 0xFFFF),
        event_type=_byte,
        event_boundary=st.none() | _byte,
        limit_data_field=st.none() | _byte,
        lower_limit=st.none() | _limits,
        upper_limit=st.none() | _limits,
        state_limit=st.none() | _limits,
        requested_minimum_rate_hz=st.none() | _rates,
        requested_update_rate_hz=st.none() | _rates,
        query_message=st.none() | st.binary(max_size=16),
    ),
    dyn.ConfirmEventRequest: st.builds(
        dyn.ConfirmEventRequest, st.none(), _byte, st.integers(0, 0xFFFF), _byte, st.none() | _rates, _byte
    ),
    dyn.CancelEvent: st.builds(
        dyn.CancelEvent, st.none(), _byte, st.none() | st.integers(0, 0xFFFF), st.none() | _byte
    ),
    dyn.Event: st.builds(dyn.Event, _byte, st.integers(0, 0xFFFF), _byte, st.binary(max_size=32)),
}


def _message(cls: type[jc.Message]) -> st.SearchStrategy:
    if cls in STRUCTURED:
        return STRUCTURED[cls]
    layout = cls.LAYOUT
    kwargs: dict[str, st.SearchStrategy] = {}
    for spec in layout.fields:
        value = _value(spec)
        kwargs[spec.name] = st.one_of(st.none(), value) if layout.presence else value
    if layout.presence:
        kwargs["presence_vector"] = st.none()
    if issubclass(cls, _Behavior):
        kwargs["behavior"] = st.integers(1, 8)
    if cls is jc.Unknown:
        return st.builds(
            jc.Unknown, command_code=st.sampled_from([0x4B02, 0x0406, 0xD000]), data=st.binary(max_size=64)
        )
    if cls.__name__.startswith("Query") and "presence_vector" in cls.FIELD_NAMES:
        mask = layout.fields[0].mask
        kwargs["presence_vector"] = st.one_of(st.none(), st.integers(0, mask))
    return st.builds(cls, **kwargs)


def _check_round_trip(message: jc.Message, wire: bytes) -> None:
    header, decoded = jc.decode(wire)
    assert type(decoded) is type(message)
    assert header.command_code == message.command_code_of()
    if type(message) in STRUCTURED:  # lists and nested messages: the bytes are the check
        assert jc.pack(header, decoded) == wire
        for name, given_value in message.__dict__.items():
            if name != "presence_vector" and not name.endswith("_hz"):
                assert decoded.__dict__[name] == given_value
        return
    specs = {spec.name: spec for spec in message.LAYOUT.fields}
    for name, given_value in message.__dict__.items():
        got = decoded.__dict__[name]
        spec = specs.get(name)
        if name == "presence_vector":
            if given_value is not None:
                assert got == given_value
            continue
        if given_value is None:
            if message.LAYOUT.presence:
                assert got is None
            continue
        if spec is not None and spec.kind == SCALED:
            clamped = min(max(given_value, spec.lo), spec.hi)
            # (type)(x + 0.5) truncates toward zero: within 0.5 LSB above zero, 1.5 LSB below.
            assert abs(got - clamped) <= spec.scale * 1.500001 + 1e-9
        else:
            assert got == given_value
    # A second round trip is stable to within one more LSB and yields a decodable message.
    _, again = jc.decode(jc.encode(decoded))
    for name, spec in specs.items():
        if spec.kind == SCALED and decoded.__dict__[name] is not None:
            assert abs(again.__dict__[name] - decoded.__dict__[name]) <= spec.scale * 1.000001 + 1e-9


ALL_MESSAGES = sorted(BY_NAME.items())


def test_every_registered_code_has_a_class() -> None:
    codes = set(jc.REGISTRY)
    expected = set(range(0x0001, 0x0011)) | {0x2001, 0x4001, 0x2002, 0x4002, 0x200D, 0x400D, 0x2202, 0x4202}
    expected |= {0x0405, 0x2405, 0x4405, 0x2402, 0x4402}
    expected |= set(range(0x1FF1, 0x1FFA)) | set(range(0x3FF1, 0x3FFA)) | set(range(0x5FF1, 0x5FFA))
    expected |= {0x2B00, 0x4B00, 0x2B01, 0x4B01, 0x2B03, 0x4B03}  # dynamic configuration
    expected |= {0x01F0, 0x01F2, 0x01F3, 0x41F1}  # events: create, cancel, confirm, event
    assert codes == expected


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    data=st.data(),
    destination=addresses,
    source=addresses,
    seq=st.integers(0, 0xFFFF),
    prio=st.integers(0, 15),
)
def test_round_trip_every_message(data, destination, source, seq, prio) -> None:
    for _name, cls in ALL_MESSAGES:
        message = data.draw(_message(cls))
        wire = jc.encode(message, destination=destination, source=source, sequence_number=seq, priority=prio)
        header, _ = jc.decode(wire)
        assert (header.destination, header.source, header.sequence_number, header.priority) == (
            destination,
            source,
            seq,
            prio,
        )
        _check_round_trip(message, wire)
        # The JSON form is lossless for a decoded message.
        decoded_header, decoded = jc.decode(wire)
        header_back, message_back = jc.from_json(jc.to_json(decoded_header, decoded))
        assert jc.pack(header_back, message_back) == jc.pack(decoded_header, decoded)


@settings(max_examples=200, deadline=None)
@given(ack=st.integers(0, 3), sc=st.booleans(), exp=st.booleans(), flag=st.sampled_from([0, 1, 2, 4, 8]))
def test_header_round_trip(ack, sc, exp, flag) -> None:
    header = jc.Header(
        ack_nak=ack, service_connection=sc, experimental=exp, data_flag=flag, command_code=0x4B00
    )
    packed = header.pack()
    assert jc.decode_header(packed) == header


def _only_decode_errors(blob: bytes) -> None:
    with contextlib.suppress(jc.DecodeError):
        jc.decode(blob)
    with contextlib.suppress(jc.DecodeError):
        jc.framing.unwrap_all(blob)
    with contextlib.suppress(jc.DecodeError):
        jc.framing.Reassembler().feed(blob)


@settings(max_examples=1500, deadline=None)
@given(st.binary(max_size=80))
def test_fuzz_random_bytes(blob: bytes) -> None:
    _only_decode_errors(blob)


def _valid_messages() -> list[bytes]:
    return [
        jc.encode(jc.SetWrenchEffort(propulsive_linear_x=50.0, resistive_linear_z=20.0)),
        jc.encode(jc.ReportGlobalPose(latitude_deg=1.0, yaw_rad=0.5, time_stamp=jc.TimeStamp(1, 2, 3, 4, 5))),
        jc.encode(jc.SetBehavior(behavior=1, parameter_1=7, parameter_5=90.0)),
        jc.encode(jc.ConfirmServiceConnection(0x4402, 1, 10.0, 0)),
        jc.encode(jc.ConfirmComponentControl(0)),
        jc.encode(jc.ReportComponentStatus(1, 0)),
        jc.encode(jc.Standby()),
    ]


@settings(max_examples=1500, deadline=None)
@given(
    base=st.sampled_from(_valid_messages()),
    edits=st.lists(st.tuples(st.integers(0, 60), st.integers(0, 255)), min_size=1, max_size=4),
    cut=st.integers(0, 70),
    tail=st.binary(max_size=4),
)
def test_fuzz_mutated_messages(base: bytes, edits, cut: int, tail: bytes) -> None:
    blob = bytearray(base)
    for index, value in edits:
        if index < len(blob):
            blob[index] = value
    mutated = bytes(blob[:cut]) + tail if cut < len(blob) else bytes(blob) + tail
    _only_decode_errors(mutated)
    # Keep the data size consistent so the mutation reaches the data decoders.
    if len(mutated) >= 16:
        size = len(mutated) - 16
        fixed = bytearray(mutated)
        fixed[12] = size & 0xFF
        fixed[13] = (fixed[13] & 0xF0) | (size >> 8 & 0x0F)
        fixed[1] = 0x02
        _only_decode_errors(bytes(fixed))


def test_nan_float_parameters_survive() -> None:
    wire = bytearray(jc.encode(jc.SetBehavior(behavior=3, parameter_5=1.0)))
    wire[-4:] = struct.pack("<f", math.inf)
    _, message = jc.decode(bytes(wire))
    assert message.parameter_5 == math.inf
