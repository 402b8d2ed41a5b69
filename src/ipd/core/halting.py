"""Halting controllers for one axis (flipper angle or heading): the thesis's plain controller and the
predictive halt beyond the thesis.

Both work on the *error* e = target - measured (heading errors taken the shortest way round): a
positive error asks for a positive command (raise the flipper tip / turn clockwise), so one
controller serves both axes. ``step(t, e)`` returns (command percent, done).

The thesis controller (3.2.3, 4.2, 4.3) commands the band speed and halts the instant |e| is inside
the tolerance; the motion then runs on for the actuation lag (SPEC.md section 6: 3.4 deg track and
5.9 deg heading halt errors). The predictive controller estimates the error rate from the last few
measurements and halts where the motion will *end* inside the tolerance: predicted e = e + de/dt *
lead, with lead the known lag (actuation + link + sensor delay). It also picks the speed band from the
predicted error, so it slows down before it arrives; after a halt it waits for the motion to settle
and, only if the settled error is outside the tolerance, makes a bounded number of creeping
corrections (never an endless back-and-forth).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

ControllerKind = Literal["thesis", "predictive"]
CONTROLLERS: tuple[str, ...] = ("thesis", "predictive")

SpeedFn = Callable[[float], float]
"""|error| -> speed percent (a fuzzy band table)."""


class ThesisHalt:
    """Band speed until |e| <= tolerance, then halt and report done (thesis fig. 3-3, 3.2.3)."""

    def __init__(self, speed: SpeedFn, tolerance_deg: float) -> None:
        self.speed = speed
        self.tolerance_deg = tolerance_deg
        self.reversals = 0

    def reset(self) -> None:
        self.reversals = 0

    def step(self, t: float, error: float) -> tuple[float, bool]:
        if abs(error) <= self.tolerance_deg:
            return 0.0, True
        return math.copysign(self.speed(abs(error)), error), False


class RateEstimator:
    """Least-squares slope of the last ``window`` (t, value) samples, deg/s."""

    def __init__(self, window: int = 5) -> None:
        self.samples: deque[tuple[float, float]] = deque(maxlen=window)

    def reset(self) -> None:
        self.samples.clear()

    def add(self, t: float, value: float) -> None:
        if self.samples and t <= self.samples[-1][0]:
            return
        self.samples.append((t, value))

    def rate(self) -> float | None:
        n = len(self.samples)
        if n < 3:
            return None
        mt = sum(s[0] for s in self.samples) / n
        mv = sum(s[1] for s in self.samples) / n
        den = sum((s[0] - mt) ** 2 for s in self.samples)
        if den <= 0.0:
            return None
        return sum((s[0] - mt) * (s[1] - mv) for s in self.samples) / den


@dataclass(frozen=True, slots=True)
class PredictiveTuning:
    """Numbers of the predictive halt; ``lead_s`` comes from the profile's lag (see builders)."""

    lead_s: float  # time from a halt command to the end of motion, as the sensor will show it
    tolerance_deg: float  # done inside this (the thesis's tolerance)
    aim_deg: float  # halt when the predicted end is this close to the target
    creep_pct: float  # speed of the corrections after a settled miss
    settle_s: float  # wait this long after a halt before judging the result
    max_corrections: int = 2
    window: int = 8


class PredictiveHalt:
    """Halt where the motion will end, from the measured rate and the known lag."""

    def __init__(self, speed: SpeedFn, tuning: PredictiveTuning) -> None:
        self.speed = speed
        self.k = tuning
        self.est = RateEstimator(tuning.window)
        self.reset()

    def reset(self) -> None:
        self.est.reset()
        self.phase = "start"
        self.t_halt = 0.0
        self.corrections = 0
        self.reversals = 0
        self._last_sign = 0.0

    def predicted(self, error: float) -> float:
        rate = self.est.rate()
        return error if rate is None else error + rate * self.k.lead_s

    def _command(self, pct: float) -> float:
        sign = math.copysign(1.0, pct) if pct else 0.0
        if sign and self._last_sign and sign != self._last_sign:
            self.reversals += 1
        if sign:
            self._last_sign = sign
        return pct

    def step(self, t: float, error: float) -> tuple[float, bool]:
        k = self.k
        self.est.add(t, error)
        if self.phase == "start":
            if abs(error) <= k.tolerance_deg:
                self.phase = "done"
                return 0.0, True
            self.phase = "approach"
        if self.phase == "done":
            return 0.0, True
        if self.phase == "settle":
            if t - self.t_halt < k.settle_s:
                return 0.0, False
            if abs(error) <= k.tolerance_deg or self.corrections >= k.max_corrections:
                self.phase = "done"
                return 0.0, True
            self.corrections += 1
            self.est.reset()
            self.est.add(t, error)
            self.phase = "approach"
        # approach
        pred = self.predicted(error)
        if abs(pred) <= k.aim_deg or (pred * error < 0.0):
            self.phase = "settle"
            self.t_halt = t
            return 0.0, False
        speed = self.speed(abs(pred))
        if self.corrections:
            speed = min(speed, k.creep_pct)
        return self._command(math.copysign(speed, error)), False


def make_halt(
    kind: str, speed: SpeedFn, tolerance_deg: float, tuning: PredictiveTuning
) -> ThesisHalt | PredictiveHalt:
    """The controller named ``kind`` ("thesis" or "predictive")."""
    if kind == "thesis":
        return ThesisHalt(speed, tolerance_deg)
    if kind == "predictive":
        return PredictiveHalt(speed, tuning)
    raise ValueError(f"unknown controller {kind!r} (expected one of {', '.join(CONTROLLERS)})")


# -- the two axes of the Andros, tuned from the profile ---------------------------------------------

TRACK_SLOW_PCT = 30.0
"""Predictive flipper approach speed inside the slow band (beyond the thesis)."""


def lead_s(profile, sensor_delay_s: float = 0.0) -> float:
    """Time from a halt decision to the end of the motion as measured: the actuation lag, the mean
    wait for the next link sample (the link sends at most 5 Hz: 0.5 * (1/link - tick) on 20 Hz
    ticks), half a tick (the halt tick comes on average half a tick after the ideal instant) and the
    sensor filter's delay. For the Andros: 0.2 + 0.075 + 0.025 = 0.3 s (+ 0.05 s compass median)."""
    wait = 0.5 * (1.0 / profile.link_rate_hz - profile.tick_s)
    return profile.actuation_lag_s + wait + 0.5 * profile.tick_s + sensor_delay_s


def track_halt(profile, controller: str) -> ThesisHalt | PredictiveHalt:
    """Flipper controller: thesis = full speed, halt inside +-1 deg (fig. 3-3)."""
    tol = profile.track_tolerance_deg
    lead = lead_s(profile)
    slow_band = profile.flipper_rate_deg_s * lead + 3.0

    def thesis_speed(_abs_e: float) -> float:
        return 100.0

    def predictive_speed(abs_pred: float) -> float:
        return 100.0 if abs_pred > slow_band else TRACK_SLOW_PCT

    tuning = PredictiveTuning(
        lead_s=lead, tolerance_deg=tol, aim_deg=0.25 * tol, creep_pct=15.0, settle_s=lead + 2 * profile.tick_s
    )
    speed = thesis_speed if controller == "thesis" else predictive_speed
    return make_halt(controller, speed, tol, tuning)


def heading_halt(profile, controller: str) -> ThesisHalt | PredictiveHalt:
    """Align-platform controller: the fuzzy turn-speed table, done inside +-4 deg (thesis 3.2.3)."""
    from ipd.core.fuzzy import ALIGN_TURN_SPEED

    tol = profile.heading_tolerance_deg
    lead = lead_s(profile, sensor_delay_s=0.5 * (profile.heading_median_window - 1) * profile.tick_s)

    def speed(abs_e: float) -> float:
        return ALIGN_TURN_SPEED.lookup(abs_e) or 0.0

    tuning = PredictiveTuning(
        lead_s=lead, tolerance_deg=tol, aim_deg=0.5, creep_pct=15.0, settle_s=lead + 3 * profile.tick_s
    )
    return make_halt(controller, speed, tol, tuning)
