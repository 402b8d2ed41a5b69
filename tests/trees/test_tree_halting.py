"""The thesis and predictive halting controllers on a toy lagged plant (5 Hz link, 0.2 s lag)."""

from __future__ import annotations

import math
from collections import deque

import pytest

from ipd.core.halting import RateEstimator, heading_halt, make_halt, track_halt
from ipd.core.profile import ANDROS


class LaggedAxis:
    """A first-order axis: rate = pct * gain, the command sampled at 5 Hz and acting 0.2 s late."""

    def __init__(self, gain_deg_s: float, x0: float) -> None:
        self.gain = gain_deg_s
        self.x = x0
        self.pending: deque[tuple[float, float]] = deque()
        self.effective = 0.0
        self.latest = 0.0

    def run(self, t0: float, t1: float, dt: float = 0.005) -> None:
        t = t0
        while t < t1 - 1e-12:
            k = round(t * 5.0, 9)
            if abs(k - round(k)) < 1e-9:
                self.pending.append((t + 0.2, self.latest))
            while self.pending and self.pending[0][0] <= t + 1e-12:
                self.effective = self.pending.popleft()[1]
            self.x += self.effective * 0.01 * self.gain * dt
            t += dt


def settle(ctrl, plant: LaggedAxis, target: float, tick: float = 0.05, t_max: float = 30.0):
    t, done = 0.0, False
    while not done and t < t_max:
        pct, done = ctrl.step(t, target - plant.x)
        plant.latest = pct
        plant.run(t, t + tick)
        t += tick
    plant.latest = 0.0
    plant.run(t, t + 1.0)
    return plant.x - target, done


@pytest.mark.parametrize("start", [-50.0, -20.0, 0.0, 35.0, 80.0])
def test_predictive_halts_the_track_closer_than_the_thesis(start):
    target = 10.0
    errs = {}
    for kind in ("thesis", "predictive"):
        ctrl = track_halt(ANDROS, kind)
        err, done = settle(ctrl, LaggedAxis(ANDROS.flipper_rate_deg_s, start), target)
        assert done
        errs[kind] = abs(err)
        assert ctrl.reversals == 0
    assert errs["predictive"] <= ANDROS.track_tolerance_deg
    assert errs["predictive"] < errs["thesis"]


@pytest.mark.parametrize("start", [-120.0, -40.0, 30.0, 170.0])
def test_predictive_halts_the_heading_inside_two_degrees(start):
    ctrl = heading_halt(ANDROS, "predictive")
    err, done = settle(ctrl, LaggedAxis(ANDROS.max_turn_rate_deg_s, start), 0.0)
    assert done
    assert abs(err) < 2.0
    assert ctrl.reversals == 0


def test_thesis_controller_is_done_the_instant_it_is_inside_the_tolerance():
    ctrl = heading_halt(ANDROS, "thesis")
    assert ctrl.step(0.0, 10.0) == (25.0, False)
    assert ctrl.step(0.05, 3.9) == (0.0, True)


def test_predictive_controller_done_at_once_if_already_there():
    ctrl = track_halt(ANDROS, "predictive")
    assert ctrl.step(0.0, 0.5) == (0.0, True)


def test_unknown_controller_is_refused():
    with pytest.raises(ValueError):
        make_halt("bang-bang", lambda e: 100.0, 1.0, None)  # type: ignore[arg-type]


def test_rate_estimator_slope():
    est = RateEstimator(5)
    assert est.rate() is None
    for i in range(6):
        est.add(i * 0.05, 3.0 * i * 0.05 + 1.0)
    assert est.rate() == pytest.approx(3.0)
    est.add(0.1, 99.0)  # out of order: ignored
    assert math.isclose(est.rate(), 3.0)
