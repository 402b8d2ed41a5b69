"""The stair-position estimator (issue 12) on appendix-B traces: exact counts, nothing counted on the
level, determinism; and how Perception and ``ipd stairs`` select it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ipd.core.frames import SensorFrame
from ipd.core.perception import Perception
from ipd.core.profile import ANDROS
from ipd.core.stair_estimator import StairEstimator
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim.tracegen import TraceSpec, generate


def _flight(spec: TraceSpec) -> StairParams:
    return StairParams(round(spec.rise_in), round(spec.run_in), spec.steps)  # as Set Behavior gives it


def _run(spec: TraceSpec, start: str = "approach"):
    tr = generate(spec)
    est = StairEstimator(ANDROS)
    est.reset(_flight(spec), "descend" if spec.mode == "descend" else "ascend", start)  # type: ignore[arg-type]
    out = [
        est.update(float(t), int(f), int(r)) for t, f, r in zip(tr.t, tr.front_adc, tr.rear_adc, strict=True)
    ]
    return tr, out


def _count_at(tr, out, t: float) -> int:
    return out[int(np.searchsorted(tr.t, t))].count


@pytest.mark.parametrize("mode", ["ascend", "descend"])
def test_noise_free_flight_counts_each_nosing(mode):
    spec = TraceSpec(
        rise_in=7.0, run_in=11.0, steps=5, mode=mode, noise_sd_counts=0.0, speed_variation=0.0, seed=4
    )
    tr, out = _run(spec)
    assert tr.count == 5
    # Within the thesis's 5 cycles (0.25 s) after each true crossing, the count is the true count.
    for ev in tr.events:
        assert _count_at(tr, out, ev.t + 0.25) == ev.count
    assert out[-1].count == 5 and out[-1].confidence > 0.9


@pytest.mark.parametrize("mode", ["ascend", "descend", "flight"])
@pytest.mark.parametrize("seed", [11, 12])
def test_texture_and_overhang_within_the_envelope_count_exactly(mode, seed):
    spec = TraceSpec(
        rise_in=7.3,
        run_in=10.6,
        steps=10 if mode == "flight" else 6,
        mode=mode,  # type: ignore[arg-type]
        sensor_height_in=5.0,
        texture_rms_in=0.05,
        overhang_in=1.25,
        noise_sd_counts=1.0,
        seed=seed,
    )
    tr, out = _run(spec, "on_flight" if mode == "flight" else "approach")
    assert out[-1].count == tr.count


@pytest.mark.parametrize("mode", ["ascend", "descend"])
def test_nothing_counted_on_the_level_before_or_after(mode):
    spec = TraceSpec(
        rise_in=7.0, run_in=10.0, steps=4, mode=mode, texture_rms_in=0.05, noise_sd_counts=1.0, seed=3
    )
    tr, out = _run(spec)
    first, last = tr.events[0].t, tr.events[-1].t
    before = [e for t, e in zip(tr.t, out, strict=True) if t < first - 0.25]
    assert before and all(e.count == 0 and e.phase == "before" for e in before)
    assert max(e.count for e in out) <= spec.steps  # never more nosings than the flight has
    after = [e for t, e in zip(tr.t, out, strict=True) if t > last + 0.5]
    assert after and all(e.count == spec.steps for e in after)
    assert out[-1].phase == "after"


def test_driving_on_a_level_floor_counts_nothing():
    """Set Behavior 1 where no flight rises ahead: 30 s driven forward over a textured floor."""
    est = StairEstimator(ANDROS)
    est.reset(StairParams(7, 11, 6), "ascend")
    rng = np.random.default_rng(5)
    counts = []
    for k in range(600):
        adc = round(212.0 + float(rng.normal(0.0, 1.0)))  # a level beam 4 in above the floor
        counts.append(est.update(k * 0.05, adc, adc, 40.0, 0.0).count)
    assert set(counts) == {0} and est.estimate is not None and est.estimate.phase == "before"


def test_deterministic():
    spec = TraceSpec(mode="ascend", steps=5, texture_rms_in=0.03, overhang_in=1.0, stops=1, seed=8)
    _, a = _run(spec)
    _, b = _run(spec)
    assert a == b


def test_perception_selects_the_estimator_or_falls_back_to_the_rules():
    p = Perception(ANDROS, "estimator")
    p.reset("ascend")
    assert p.counter_used == "rules" and p.fallback and "flight" in p.fallback
    p.reset("ascend", StairParams(7, 11, 6))
    pc = p.update(SensorFrame(0.0, ir_front_adc=212, ir_rear_adc=212, ir_age_s=0.0), 0, 0.0)
    assert pc.counter == "estimator" and pc.flight_phase == "before" and pc.step_confidence > 0.999
    assert pc.flight_distance_in is not None and pc.flight_distance_in < 0.0
    with pytest.raises(ValueError):
        Perception(ANDROS, "guess")
    rules = Perception(ANDROS, "rules")
    rules.reset("ascend", StairParams(7, 11, 6))
    assert rules.update(SensorFrame(0.0, ir_front_adc=212, ir_rear_adc=212, ir_age_s=0.0)).counter == "rules"


def _stairs(*args):
    return subprocess.run([sys.executable, "-m", "ipd", "stairs", *args], capture_output=True, text=True)


def test_ipd_stairs_counter_estimator(tmp_path):
    spec = TraceSpec(rise_in=7.2, run_in=10.8, steps=5, mode="ascend", texture_rms_in=0.05, seed=2)
    tr = generate(spec)
    path = tmp_path / "trace.csv"
    tr.write_csv(path)
    out = _stairs(str(path), "--json", "--counter", "estimator", "--stairs", "7,11,5")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["counter"] == "estimator" and summary["count"] == tr.count
    fallback = _stairs(str(path), "--json", "--counter", "estimator")
    assert fallback.returncode == 0 and "rules" in fallback.stderr and len(fallback.stderr.splitlines()) == 1
    assert json.loads(fallback.stdout.strip().splitlines()[-1])["counter"] == "rules"
    bad = _stairs(str(path), "--counter", "estimator", "--stairs", "7,eleven,5")
    assert bad.returncode == 2 and "--stairs" in bad.stderr and "Traceback" not in bad.stderr


def test_a_saturated_pitch_stands_for_every_pitch_up_to_the_steepest_flight_the_numbers_allow():
    """Beyond the TCM2's rail the body may be steeper than the nominal flight (6 / 12 in may be
    6.5 / 11.5: 29.5 deg, not 26.6): the alternatives reach that, no more than pitch_step_deg apart."""
    tu = ANDROS.stair_estimator
    est = StairEstimator(ANDROS)
    est.reset(StairParams(6.0, 12.0, 27), "ascend")
    est.update(0.0, None, None, 0.0, tu.inclinometer_limit_deg)
    lo, hi = est.lo, est.hi
    pitches = np.degrees([alt[0] for alt in est._pose_pitches(lo, hi)])
    steepest = np.degrees(np.arctan2(6.0 + tu.dimension_tol_in, 12.0 - tu.dimension_tol_in))
    grid = np.sort(np.unique(np.round(np.r_[pitches, tu.inclinometer_limit_deg], 6)))
    assert grid[0] == pytest.approx(tu.inclinometer_limit_deg) and grid[-1] == pytest.approx(steepest)
    assert np.diff(grid).max() <= tu.pitch_step_deg + 1e-9
    est.update(0.05, None, None, 0.0, 12.0)  # off the rail: the reading is the pitch
    assert len(est._pose_pitches(lo, hi)) == 1
