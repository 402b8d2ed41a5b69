"""Condition behaviours: the protocol arbiter's test and the waits that trigger protocol stages.

Waits are RUNNING until their event, SUCCESS on it, FAILURE on a timeout (the robot has stalled).
"""

from __future__ import annotations

from py_trees.common import Status

from ipd.core.profile import ANDROS, PlatformProfile
from ipd.trees.base import (
    COMPASS,
    COUNTER_STEPS,
    PERCEPTS,
    STAIR_PITCH,
    STAIR_PROTOCOL,
    STAIR_STEPS,
    IPDBehaviour,
    is_stale,
)


class IsProtocol(IPDBehaviour):
    """The protocol arbiter's choice (thesis 3.2.3): success if the flight calls for ``protocol``."""

    READS = (STAIR_PROTOCOL,)

    def __init__(self, name: str, protocol: int, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        self.protocol = protocol

    def update(self) -> Status:
        chosen = self.read(STAIR_PROTOCOL)
        self.feedback_message = f"arbiter chose {chosen}"
        return Status.SUCCESS if chosen == self.protocol else Status.FAILURE


class _Wait(IPDBehaviour):
    """Shared timeout handling of the waits."""

    def __init__(self, name: str, profile: PlatformProfile = ANDROS, timeout_s: float = 180.0) -> None:
        super().__init__(name, profile)
        self.timeout_s = timeout_s
        self.t0: float | None = None

    def initialise(self) -> None:
        self.t0 = None

    def update(self) -> Status:
        p = self.percepts
        if p is None:
            return self.fail("no percepts")
        self.t0 = p.t if self.t0 is None else self.t0
        if self.reached(p):
            return Status.SUCCESS
        if p.t - self.t0 > self.timeout_s:
            return self.fail(f"{self.name}: timed out after {self.timeout_s:.0f} s")
        return Status.RUNNING

    def reached(self, p) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError


class WaitForSteps(_Wait):
    """Wait until the stair counter guard has counted a step number (thesis 3.2.5, 3.2.7): a fixed
    count (``count=2``: "after two steps have passed") or relative to the flight (``from_end=0``: the
    last step; ``from_end=2``: the third to last)."""

    READS = (PERCEPTS, COUNTER_STEPS, STAIR_STEPS)

    def __init__(
        self,
        name: str,
        count: int | None = None,
        from_end: int | None = None,
        profile: PlatformProfile = ANDROS,
        timeout_s: float = 180.0,
    ) -> None:
        if (count is None) == (from_end is None):
            raise ValueError("give exactly one of count or from_end")
        super().__init__(name, profile, timeout_s)
        self.count = count
        self.from_end = from_end
        self.wanted: int | None = None
        self.counted: int | None = None

    def initialise(self) -> None:
        super().initialise()
        steps = self.read(STAIR_STEPS)
        if self.count is not None:
            self.wanted = self.count
        else:
            assert self.from_end is not None
            self.wanted = None if steps is None else max(1, int(steps) - self.from_end)

    def update(self) -> Status:
        if self.wanted is None:
            return self.fail("flight length unknown")
        return super().update()

    def reached(self, p) -> bool:
        self.counted = self.read(COUNTER_STEPS, 0)
        self.feedback_message = f"step {self.counted} of {self.wanted}"
        return self.counted >= self.wanted

    def extras(self) -> dict:
        return {"wanted": self.wanted, "counted": self.counted}


class FindLandingEdge(_Wait):
    """The landing edge by the stair counter's "end of world" (thesis 2.3.1, 3.2.7)."""

    READS = (PERCEPTS,)

    def reached(self, p) -> bool:
        return bool(p.end_of_world)


PITCH_MODES = ("level", "on_flight", "over_apex", "nose_rising")


class WaitForPitch(_Wait):
    """Wait until the chassis pitch (compass tilt, thesis 2.3.3) reaches a band that marks a place on
    the flight: ``level`` (|pitch| <= ``level_deg`` for ``hold_s``: on the landing or the floor) or
    ``on_flight`` (nose down by at least ``fraction`` x beta: the main tracks are on the stairs,
    thesis 3.2.7) or ``over_apex`` (climbing, the pitch has fallen to ``fraction`` x the highest
    pitch seen since the wait began: the body is tipping onto the landing). The apex is relative to
    the peak, not to beta, because a short flight never pitches the body to beta (a 2-step flight
    under a 40 in chassis tops out near asin(2 rise / 40)); a peak under ``min_peak_deg`` is no
    climb and triggers nothing. ``nose_rising`` (descending): once the body has pitched nose down by
    ``fraction`` x beta (on the stair line), the pitch has risen ``rise_deg`` above the lowest seen
    since: something ahead (the floor, under front tracks in line with the stair line) is lifting
    the nose, and the IR beams with it, off the stair line. Fails if the compass is silent."""

    READS = (PERCEPTS, STAIR_PITCH)

    def __init__(
        self,
        name: str,
        mode: str = "level",
        profile: PlatformProfile = ANDROS,
        level_deg: float = 4.0,
        hold_s: float = 0.5,
        fraction: float = 0.7,
        timeout_s: float = 180.0,
        min_peak_deg: float = 5.0,
        rise_deg: float = 2.0,
    ) -> None:
        if mode not in PITCH_MODES:
            raise ValueError(f"mode must be one of {', '.join(PITCH_MODES)}, not {mode!r}")
        super().__init__(name, profile, timeout_s)
        self.mode = mode
        self.level_deg = level_deg
        self.hold_s = hold_s
        self.fraction = fraction
        self.min_peak_deg = min_peak_deg
        self.rise_deg = rise_deg
        self.since: float | None = None
        self.peak_deg: float | None = None

    def initialise(self) -> None:
        super().initialise()
        self.since = None
        self.peak_deg = None

    def update(self) -> Status:
        p = self.percepts
        if p is not None and is_stale(p, COMPASS):
            return self.fail("compass silent")
        return super().update()

    def extras(self) -> dict:
        if self.mode == "over_apex":
            return {"peak_deg": self.peak_deg}
        return {"trough_deg": self.peak_deg} if self.mode == "nose_rising" else {}

    def reached(self, p) -> bool:
        pitch = p.pitch_deg
        if pitch is None:
            self.since = None
            return False
        self.feedback_message = f"pitch {pitch:+.1f} deg"
        if self.mode == "on_flight":
            return pitch <= -self.fraction * self.read(STAIR_PITCH, 0.0)
        if self.mode == "over_apex":
            self.peak_deg = pitch if self.peak_deg is None else max(self.peak_deg, pitch)
            return self.peak_deg >= self.min_peak_deg and pitch <= self.fraction * self.peak_deg
        if self.mode == "nose_rising":  # peak_deg holds the trough (the most nose-down) here
            self.peak_deg = pitch if self.peak_deg is None else min(self.peak_deg, pitch)
            on_line = self.peak_deg <= -self.fraction * self.read(STAIR_PITCH, 0.0)
            return on_line and pitch >= self.peak_deg + self.rise_deg
        if abs(pitch) > self.level_deg:
            self.since = None
            return False
        self.since = p.t if self.since is None else self.since
        return p.t - self.since >= self.hold_s
