from __future__ import annotations

import pytest

from ipd.core.profile import StairCounterTuning
from ipd.core.stair_counter import SecondDifference, StairCounter, count_trace
from ipd.hardware.sim.tracegen import TraceSpec, envelope, generate


def v_wave(n_steps: int, period: int = 30, lo: float = 60, hi: float = 160) -> list[float]:
    """Counts over an ideal flight: rising to a nosing (max), falling into the pocket."""
    out = []
    for _ in range(n_steps):
        out += [lo + (hi - lo) * i / (period // 2) for i in range(period // 2)]
        out += [hi - (hi - lo) * i / (period // 2) for i in range(period // 2)]
    return out


def test_second_difference_is_negative_at_a_maximum_of_counts():
    d2 = SecondDifference()
    values = [d2.update(x) for x in [0, 10, 20, 30, 20, 10, 0, -10]]
    assert min(values) < 0 and values.index(min(values)) in (4, 5, 6)


def test_forward_is_front_first_and_backward_rear_first():
    sig = v_wave(4)
    lag = 3
    fwd = count_trace(sig[lag:], sig[:-lag])  # rear sees the same profile `lag` samples later
    assert [e.delta for e in fwd] == [1, 1, 1, 1]
    back = count_trace(sig[:-lag], sig[lag:])
    assert [e.delta for e in back] == [-1, -1, -1, -1]


def test_stop_with_nosing_between_sensors_counts_once():
    sig = v_wave(2)
    lag = 3
    front, rear = sig[lag:], sig[:-lag]
    i = 15 + lag - lag + 1  # front just past its first maximum, rear not yet
    front = front[:i] + [front[i]] * 40 + front[i:]
    rear = rear[:i] + [rear[i]] * 40 + rear[i:]
    assert sum(e.delta for e in count_trace(front, rear)) == 2


def test_flat_noise_counts_nothing():
    import numpy as np

    rng = np.random.default_rng(0)
    f = list(np.round(150 + rng.normal(0, 0.8, 2000)))
    r = list(np.round(150 + rng.normal(0, 0.8, 2000)))
    assert count_trace(f, r) == []


def test_missing_samples_do_not_raise():
    c = StairCounter(StairCounterTuning())
    for x in [None, 100, None, 120]:
        c.update(x, x)
    assert c.count == 0


@pytest.mark.parametrize("height", [3.0, 5.5, 8.0])
@pytest.mark.parametrize("speed", [2.0, 8.0])
def test_counts_a_flight_at_the_envelope_corners(height, speed):
    tr = generate(
        TraceSpec(mode="flight", steps=12, sensor_height_in=height, speed_in_s=speed, spike_prob=0.01)
    )
    events = count_trace(list(tr.front_adc), list(tr.rear_adc))
    assert tr.count >= 2
    assert sum(e.delta for e in events) == tr.count


def test_slip_back_takes_steps_off():
    tr = generate(TraceSpec(mode="flight", steps=12, speed_in_s=4.0, slips=(2,), seed=5))
    events = count_trace(list(tr.front_adc), list(tr.rear_adc))
    assert [e.delta for e in tr.events].count(-1) == 2
    assert [e.delta for e in events] == [e.delta for e in tr.events]


def test_the_flight_envelope_is_counted_exactly():
    specs = envelope(20, seed=7, mode="flight")
    ok = 0
    for spec in specs:
        tr = generate(spec)
        ok += sum(e.delta for e in count_trace(list(tr.front_adc), list(tr.rear_adc))) == tr.count
    assert ok >= 0.95 * len(specs)


def test_detection_delay_is_near_the_thesis_five_cycles():
    tr = generate(TraceSpec(mode="flight", steps=12, speed_in_s=5.0, seed=2))
    events = count_trace(list(tr.front_adc), list(tr.rear_adc))
    assert len(events) == len(tr.events)
    delays = [e.tick * 0.05 - t.t for e, t in zip(events, tr.events, strict=True)]
    assert all(0 < d <= 8 * 0.05 for d in delays)


def test_a_turn_far_below_the_nosing_level_is_not_a_nosing():
    """The level gate: after a flight, a small hump of the reading (the chassis rocking at the
    apex) well below the level the nosings peaked at is not counted."""
    lag = 3
    sig = v_wave(3)
    hump = [60.0] * 10 + [60 + i for i in range(12)] + [72 - i for i in range(12)] + [60.0] * 10
    front, rear = sig[lag:] + hump, sig[:-lag] + hump
    assert [e.delta for e in count_trace(front, rear)] == [1, 1, 1]


def test_reversal_just_short_of_a_nosing_is_not_a_crossing():
    """Both sensors on the riser, the robot turns back before the front reaches the nosing: both
    readings turn at once, which the trend test reads as a reversal, not as two crossings."""
    up = [60 + 4 * i for i in range(20)]  # approaching a nosing (count rising) ...
    front = up + up[::-1]  # ... and backing away at the same instant
    rear = [x - 15 for x in front]
    assert count_trace(front, rear) == []


@pytest.mark.parametrize("seed", range(6))
def test_stop_with_a_nosing_between_then_back_off_counts_right(seed):
    spec = TraceSpec(mode="flight", steps=12, stop_between=True, reverse_between=True, seed=seed)
    tr = generate(spec)
    events = count_trace(list(tr.front_adc), list(tr.rear_adc))
    assert sum(e.delta for e in events) == tr.count


def _counts(distances: list[float]) -> list[float]:
    from ipd.core.calibration import gp2d12_adc
    from ipd.core.profile import ANDROS

    return [round(gp2d12_adc(d, ANDROS.gp2d12)) for d in distances]


def _level_descent(steps: int, ramp: int, lag: int = 3, tread: int = 30) -> tuple[list, list]:
    """A beam carried above the flight (chassis level on its flippers): a plateau over each tread,
    then the next tread a rise further, reached in ``ramp`` samples; the rear ``lag`` samples late."""
    d, out = 6.0, []
    for _ in range(steps):
        out += [d] * tread
        out += [d + 6.0 * (i + 1) / ramp for i in range(ramp)]
        d += 6.0
    out += [d] * tread
    front = _counts(out)
    return front[lag:], front[:-lag]


def test_a_level_beam_counts_each_drop_off_once():
    """Rule 5: no V, a staircase of jumps (thesis 2.3.1's end of world, at every nosing)."""
    front, rear = _level_descent(3, ramp=1)
    assert [e.delta for e in count_trace(front, rear)] == [1, 1, 1]


def test_a_steep_ramp_counts_only_when_the_controller_says_it_is_moving():
    """A tilted beam sweeps down the riser: a ramp, which from the signal alone could be a restart
    after a stop on a V flank; the drive hint tells a tread from a stop."""
    front, rear = _level_descent(3, ramp=6)
    assert count_trace(front, rear) == []
    c = StairCounter()
    deltas = [c.update(f, r, drive_sign=1) for f, r in zip(front, rear, strict=True)]
    assert [d for d in deltas if d] == [1, 1, 1]
    c = StairCounter()
    assert not any(c.update(f, r, drive_sign=0) for f, r in zip(front, rear, strict=True))


def test_the_descent_envelope_is_counted_exactly():
    """Rule 6 at work: while the chassis tips over the landing edge the rear beam's reading turns
    (a sweep, not a nosing); a rear-first turn counts only once the front repeats it at the same
    distance, so the sweep no longer takes a step off."""
    from ipd.core.frames import SensorFrame
    from ipd.core.perception import Perception

    specs = envelope(20, seed=3, mode="descend")
    ok = 0
    for spec in specs:
        tr = generate(spec)
        p = Perception()
        p.reset("descend")
        count = 0
        for t, f, r in zip(tr.t, tr.front_adc, tr.rear_adc, strict=True):
            count = p.update(
                SensorFrame(float(t), ir_front_adc=int(f), ir_rear_adc=int(r), ir_age_s=0.0)
            ).step_count
        ok += count == tr.count
    assert ok >= 0.9 * len(specs)


# Rule 8 (docs/stair_counter.md): on a descent, with the drive hint forward, the robot can only go
# down the stairs, so a second turn of the front while both beams sweep together is not a step back.
SWEEP_FRONT = [100] * 8 + [110, 120, 130, 140, 130, 120, 110, 115, 125, 135, 125, 115, 105] + [100] * 4
SWEEP_REAR = [100] * 8 + [105, 110, 115, 120, 125, 130, 133, 136, 139, 140, 132, 124, 116] + [110] * 4


def _sweep_count(drive_sign, downhill) -> tuple[int, list[int]]:
    c = StairCounter(downhill=downhill)
    events = [c.update(f, r, drive_sign) for f, r in zip(SWEEP_FRONT, SWEEP_REAR, strict=True)]
    return c.count, [e for e in events if e]


def test_descent_forward_sweep_counts_one_nosing_once():
    assert _sweep_count(1, 1) == (1, [1])


def test_uphill_drive_leaves_the_two_way_pairing():
    # an ascent commanded up: either way is possible (a slip), so rule 8 stays off
    assert _sweep_count(1, -1) == _sweep_count(None, None)


def test_generated_touch_and_go_traces_count_exactly():
    # Two generator traces the rules before rule 9 miscounted (docs/stair_counter.md): a front
    # touch-and-go with a nosing between the sensors, and a slip back ending with the rear just past one.
    common = dict(mode="ascend", steps=4, stops=2, speed_variation=0.3)
    specs = [
        TraceSpec(
            rise_in=8.04,
            run_in=11.75,
            sensor_height_in=7.08,
            speed_in_s=4.06,
            stop_between=True,
            reverse_between=True,
            noise_sd_counts=0.62,
            spike_prob=0.00056,
            seed=268710266,
            **common,
        ),
        TraceSpec(
            rise_in=7.67,
            run_in=10.27,
            sensor_height_in=6.17,
            speed_in_s=7.80,
            slips=(2,),
            noise_sd_counts=0.70,
            spike_prob=0.0019,
            seed=1466870536,
            **common,
        ),
    ]
    for spec in specs:
        tr = generate(spec)
        assert sum(e.delta for e in count_trace(list(tr.front_adc), list(tr.rear_adc))) == tr.count


def _tilted_descent(steps: int, lag: int = 8) -> tuple[list, list]:
    """Rule 5b: the chassis stood on its flipper tips (protocol 1, D1.3-D1.4) carries the beams
    ~12.5 in above the last tread, tilted 11-21 deg: a plateau, then the riser swept at 0.5 in a
    sample, slow enough that each sample passes the plateau's steadiness test."""
    d, out = 12.5, []
    for _ in range(steps):
        out += [d] * 30
        out += [d + 0.5 * (i + 1) for i in range(16)]
        d += 8.0
    out += [d] * 30
    front = _counts(out)
    return front[lag:], front[:-lag]


@pytest.mark.parametrize("steps", [1, 2])
def test_a_slow_ramp_driven_downhill_counts_one_step_per_riser(steps):
    front, rear = _tilted_descent(steps)
    c = StairCounter(downhill=1)  # as Perception.reset("descend") sets it
    deltas = [c.update(f, r, drive_sign=1) for f, r in zip(front, rear, strict=True)]
    assert [d for d in deltas if d] == [1] * steps  # front and rear pair into one step each
    assert c.pending is None


def test_a_slow_ramp_is_not_a_nosing_without_the_downhill_drive():
    """Without rule 8's one-way mode (an ascent's hint, a logged trace) the ramp stays ambiguous."""
    front, rear = _tilted_descent(1)
    assert count_trace(front, rear) == []
    for downhill, drive in ((None, 1), (-1, 1), (1, 0)):
        c = StairCounter(downhill=downhill)
        assert not any(c.update(f, r, drive_sign=drive) for f, r in zip(front, rear, strict=True))


# Rule 10 (docs/stair_counter.md): in rule 8's one-way mode a lead turn while the compass pitch
# jumps is the chassis rotating (both beams sweep), not a crossing on its own; the trailing
# sensor's turn after it, in drive order, still counts that nosing once.
LEAD_TURN = [100] * 8 + [110, 120, 130, 140, 130, 120, 110, 100] + [100] * 12
TRAIL_FLAT = [100] * len(LEAD_TURN)
TRAIL_TURN = [100] * 14 + [110, 120, 130, 140, 130, 120, 110, 100] + [100] * 6


def _pitched_count(rear: list[int], pitch: list[float]) -> int:
    c = StairCounter(downhill=1)  # as Perception.reset("descend") sets it
    for f, r, p in zip(LEAD_TURN, rear, pitch, strict=True):
        c.update(f, r, drive_sign=1, pitch_deg=p)
    return c.count


def test_a_lead_turn_while_the_pitch_jumps_is_a_sweep():
    steady = [-20.0] * len(LEAD_TURN)
    jump = [-20.0] * 10 + [-28.0] * (len(LEAD_TURN) - 10)  # 8 deg at the front's peak (tick 12)
    assert _pitched_count(TRAIL_FLAT, steady) == 1
    assert _pitched_count(TRAIL_FLAT, jump) == 0
    assert _pitched_count(TRAIL_TURN, jump) == 1  # the trail's crossing after it counts it once
