from __future__ import annotations

from ipd.core.end_of_world import EndOfWorld
from ipd.core.frames import SensorFrame
from ipd.core.perception import Perception
from ipd.hardware.sim.tracegen import TraceSpec, generate


def test_jump_detected_once_and_latched():
    e = EndOfWorld(jump_in=2.5)
    e.arm()
    fired = [e.update(d) for d in [5.0] * 20 + [12.0] * 10]
    assert fired.count(True) == 1 and e.detected


def test_not_armed_never_fires():
    e = EndOfWorld()
    assert not any(e.update(d) for d in [5.0] * 10 + [15.0] * 10)


def test_noise_and_a_spike_do_not_fire():
    e = EndOfWorld()
    e.arm()
    xs = [5.0 + 0.1 * ((i * 7) % 5 - 2) for i in range(50)]
    xs[20] = 30.0
    assert not any(e.update(d) for d in xs)


def test_descent_landing_edge_is_step_one():
    tr = generate(TraceSpec(mode="descend", steps=5, seed=3))
    p = Perception()
    p.reset("descend")
    first = None
    for t, f, r in zip(tr.t, tr.front_adc, tr.rear_adc, strict=True):
        pc = p.update(SensorFrame(float(t), ir_front_adc=int(f), ir_rear_adc=int(r), ir_age_s=0.0))
        if pc.end_of_world and first is None:
            first = pc
    assert first is not None and first.step_count == 1 and first.step_event == 1
    assert abs(first.t - tr.end_of_world_t) < 0.3


def test_rear_view_of_the_landing_edge_confirms_step_one():
    """The rear's jump at the edge pairs with the front's: the count never drops back to 0."""
    for seed in range(4):
        tr = generate(TraceSpec(mode="descend", steps=4, seed=seed))
        p = Perception()
        p.reset("descend")
        counts = []
        for t, f, r in zip(tr.t, tr.front_adc, tr.rear_adc, strict=True):
            pc = p.update(SensorFrame(float(t), ir_front_adc=int(f), ir_rear_adc=int(r), ir_age_s=0.0))
            if pc.end_of_world:
                counts.append(pc.step_count)
        assert min(counts) >= 1 and counts[-1] == tr.count == 4
