"""Condition behaviours: the protocol arbiter's test and the waits that trigger protocol stages.

Waits are RUNNING until their event and SUCCESS on it; the ``Timeout`` decorator the builders put
around each wait (``ipd.trees.decorators``) makes one FAILURE when the robot has stalled.
"""

from __future__ import annotations

import typing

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

if typing.TYPE_CHECKING:
    from ipd.core.perception import Percepts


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
    """A wait: RUNNING until ``reached`` (SUCCESS); a ``Timeout`` around it bounds how long."""

    def update(self) -> Status:
        p = self.percepts
        if p is None:
            return self.fail("no percepts")
        return Status.SUCCESS if self.reached(p) else Status.RUNNING

    def reached(self, p: Percepts) -> bool:  # pragma: no cover - abstract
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
    ) -> None:
        if (count is None) == (from_end is None):
            raise ValueError("give exactly one of count or from_end")
        super().__init__(name, profile)
        self.count = count
        self.from_end = from_end
        self.wanted: int | None = None
        self.counted: int | None = None

    def initialise(self) -> None:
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

    def reached(self, p: Percepts) -> bool:
        self.counted = self.read(COUNTER_STEPS, 0)
        self.feedback_message = f"step {self.counted} of {self.wanted}"
        return self.counted >= self.wanted

    def extras(self) -> dict:
        return {"wanted": self.wanted, "counted": self.counted}


class FindLandingEdge(_Wait):
    """The landing edge by the stair counter's "end of world" (thesis 2.3.1, 3.2.7)."""

    READS = (PERCEPTS,)

    def reached(self, p: Percepts) -> bool:
        return bool(p.end_of_world)


class _PitchWait(_Wait):
    """A wait on the chassis pitch (compass tilt, thesis 2.3.3): a band that marks a place on the
    flight. Fails if the compass is silent; a pitch not yet known is not reached."""

    READS = (PERCEPTS, STAIR_PITCH)

    def update(self) -> Status:
        p = self.percepts
        if p is not None and is_stale(p, COMPASS):
            return self.fail("compass silent")
        return super().update()

    def reached(self, p: Percepts) -> bool:
        if p.pitch_deg is None:
            self.lost()
            return False
        self.feedback_message = f"pitch {p.pitch_deg:+.1f} deg"
        return self.pitch_reached(p.t, p.pitch_deg)

    def lost(self) -> None:
        """The pitch is unknown this tick (what a hold must forget)."""

    def pitch_reached(self, t: float, pitch: float) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError


class WaitForLevel(_PitchWait):
    """|pitch| <= ``level_deg`` for ``hold_s``: the body rests on the landing or the floor."""

    def __init__(
        self, name: str, profile: PlatformProfile = ANDROS, level_deg: float = 4.0, hold_s: float = 0.5
    ) -> None:
        super().__init__(name, profile)
        self.level_deg = level_deg
        self.hold_s = hold_s
        self.since: float | None = None

    def initialise(self) -> None:
        self.since = None

    def lost(self) -> None:
        self.since = None

    def pitch_reached(self, t: float, pitch: float) -> bool:
        if abs(pitch) > self.level_deg:
            self.since = None
            return False
        self.since = t if self.since is None else self.since
        return t - self.since >= self.hold_s


class WaitForNoseDown(_PitchWait):
    """Nose down by at least ``fraction`` x beta: the main tracks are on the stairs (thesis 3.2.7)."""

    def __init__(self, name: str, profile: PlatformProfile = ANDROS, fraction: float = 0.7) -> None:
        super().__init__(name, profile)
        self.fraction = fraction

    def pitch_reached(self, t: float, pitch: float) -> bool:
        return pitch <= -self.fraction * self.read(STAIR_PITCH, 0.0)


class WaitForApex(_PitchWait):
    """Climbing, the pitch has fallen to ``fraction`` x the highest pitch seen since the wait began:
    the body is tipping onto the landing. The apex is relative to the peak, not to beta, because a
    short flight never pitches the body to beta (a 2-step flight under a 40 in chassis tops out near
    asin(2 rise / 40)); a peak under ``min_peak_deg`` is no climb and triggers nothing."""

    def __init__(
        self, name: str, profile: PlatformProfile = ANDROS, fraction: float = 0.7, min_peak_deg: float = 5.0
    ) -> None:
        super().__init__(name, profile)
        self.fraction = fraction
        self.min_peak_deg = min_peak_deg
        self.peak_deg: float | None = None

    def initialise(self) -> None:
        self.peak_deg = None

    def pitch_reached(self, t: float, pitch: float) -> bool:
        self.peak_deg = pitch if self.peak_deg is None else max(self.peak_deg, pitch)
        return self.peak_deg >= self.min_peak_deg and pitch <= self.fraction * self.peak_deg

    def extras(self) -> dict:
        return {"peak_deg": self.peak_deg}


class WaitForNoseRising(_PitchWait):
    """Descending: once the body has pitched nose down by ``fraction`` x beta (on the stair line),
    the pitch has risen ``rise_deg`` above the lowest seen since: something ahead (the floor, under
    front tracks in line with the stair line) is lifting the nose, and the IR beams with it, off the
    stair line."""

    def __init__(
        self, name: str, profile: PlatformProfile = ANDROS, fraction: float = 0.7, rise_deg: float = 2.0
    ) -> None:
        super().__init__(name, profile)
        self.fraction = fraction
        self.rise_deg = rise_deg
        self.trough_deg: float | None = None

    def initialise(self) -> None:
        self.trough_deg = None

    def pitch_reached(self, t: float, pitch: float) -> bool:
        self.trough_deg = pitch if self.trough_deg is None else min(self.trough_deg, pitch)
        on_line = self.trough_deg <= -self.fraction * self.read(STAIR_PITCH, 0.0)
        return on_line and pitch >= self.trough_deg + self.rise_deg

    def extras(self) -> dict:
        return {"trough_deg": self.trough_deg}
