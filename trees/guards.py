"""The guards that run beside the protocol in a ``Parallel`` (thesis 3.2.3, fig. 3-4): the skew
alignment guard and the stair counter guard. A guard never succeeds: it is RUNNING while all is well
and FAILURE when the behaviour must end, which fails the parallel and so the behaviour."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from py_trees.common import Status

from ipd.core.fuzzy import SkewVerdict, heading_error_deg, skew_verdict
from ipd.core.halting import lead_s
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.trees.base import (
    CMD_DRIVE,
    CMD_SKEW_TURN,
    CMD_STOP,
    COMPASS,
    COUNTER_STEPS,
    EVIDENCE,
    IR,
    LEVEL_DEG,
    PERCEPTS,
    SKEW_ERROR,
    SKEW_MAX,
    STAIR_HEADING,
    IPDBehaviour,
    is_stale,
)


class SkewAlignmentGuard(IPDBehaviour):
    """Skew alignment (thesis 3.2.3, fig. 3-6): |heading - stair heading| 5-10 deg -> turn against the
    slip at 15 %, 10-25 -> 25 %, > 25 -> stop the robot and fail; rotation stops under the 6 deg
    tolerance. It writes only ``cmd/skew_turn_pct`` (added to the drive's command) and, to stop,
    ``cmd/stop``: it never touches the linear command otherwise."""

    READS = (PERCEPTS, STAIR_HEADING)
    WRITES = (CMD_SKEW_TURN, CMD_STOP, SKEW_ERROR, SKEW_MAX)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        self.error_deg: float | None = None
        self.max_skew_deg = 0.0
        self.correcting = False

    def initialise(self) -> None:
        self.max_skew_deg = 0.0
        self.correcting = False

    def update(self) -> Status:
        p = self.percepts
        target = self.read(STAIR_HEADING)
        if p is None or target is None or is_stale(p, COMPASS):
            self.write(CMD_SKEW_TURN, 0.0)
            self.write(CMD_STOP, True)
            return self.fail("compass silent: safe stop")
        if p.heading_deg is None:  # warming up: hold
            self.write(CMD_SKEW_TURN, 0.0)
            return Status.RUNNING
        self.error_deg = heading_error_deg(target, p.heading_deg)
        self.max_skew_deg = max(self.max_skew_deg, abs(self.error_deg))
        self.write(SKEW_ERROR, self.error_deg)
        self.write(SKEW_MAX, self.max_skew_deg)
        verdict, pct = skew_verdict(self.error_deg, self.profile.skew_tolerance_deg)
        if verdict is SkewVerdict.STOP:
            self.write(CMD_SKEW_TURN, 0.0)
            self.write(CMD_STOP, True)
            return self.fail(f"skew {self.error_deg:+.1f} deg beyond 25: stopped")
        self.correcting = verdict is SkewVerdict.CORRECT
        self.write(CMD_SKEW_TURN, pct)
        self.feedback_message = f"skew {self.error_deg:+.1f} deg, turn {pct:+.0f} %"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.bb is not None:
            self.write(CMD_SKEW_TURN, 0.0)

    def extras(self) -> dict:
        return {"skew_deg": self.error_deg, "max_skew_deg": self.max_skew_deg, "correcting": self.correcting}


class StairCounterGuard(IPDBehaviour):
    """Stair counter (thesis 3.2.3, 2.3.1): publishes the signed step count (front sensor first = +1,
    rear first = -1, so a slip back takes steps off) for the stage triggers. Fails with a safe stop if
    the IR sensors go silent."""

    READS = (PERCEPTS,)
    WRITES = (COUNTER_STEPS, CMD_STOP)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        self.steps = 0
        self.end_of_world = False

    def update(self) -> Status:
        p = self.percepts
        if p is None or is_stale(p, IR):
            self.write(CMD_STOP, True)
            return self.fail("stair counter silent: safe stop")
        self.steps = int(p.step_count)
        self.end_of_world = bool(p.end_of_world)
        self.write(COUNTER_STEPS, self.steps)
        self.feedback_message = f"{self.steps} steps"
        return Status.RUNNING

    def extras(self) -> dict:
        return {"steps": self.steps, "end_of_world": self.end_of_world}


@dataclass(slots=True)
class ClimbEvidence:
    """What the behaviour has seen of the flight, for the checks that end it (``EvidenceAgrees``)
    and the wrong-place tests: travel dead-reckoned along the tracks (inches), the pitch extremes
    read, the count's history. The travel is the commanded drive's under either counter, never the
    stair-position estimator's ``flight_distance_in``: the estimator's count *is* its position on the
    flight, so its distance would always agree with its count, and the check would test nothing."""

    travel_in: float = 0.0
    max_pitch_deg: float | None = None
    min_pitch_deg: float | None = None
    pitch_deg: float | None = None
    steps: int = 0
    max_steps: int = 0
    steps_taken_off: int = 0  # the count went down (a slide back): the travel has an unknown excess
    travel_at_first_step: float | None = None
    travel_at_max_steps: float | None = None
    travel_at_first_tilt: float | None = None  # the pitch first left the level band

    def travel_since_first_step(self) -> float | None:
        return None if self.travel_at_first_step is None else self.travel_in - self.travel_at_first_step


class EvidenceGuard(IPDBehaviour):
    """Keeps the ``ClimbEvidence`` of the stair task beside the protocol (never fails, never
    commands). Travel is the commanded linear X (the drive in force: what the runner output last
    tick) through the lag model of ``ipd.core.halting.lead_s``: a command acts ``lead_s`` later
    (actuation lag + the 5 Hz link's mean wait + half a tick), at ``max_speed_in_s`` per 100 %."""

    READS = (PERCEPTS, CMD_DRIVE, CMD_STOP)
    WRITES = (EVIDENCE,)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        self.evidence = ClimbEvidence()
        self._delay = deque([0.0] * max(1, round(lead_s(profile) / profile.tick_s)))
        self._t: float | None = None

    def initialise(self) -> None:
        self.evidence = ClimbEvidence()
        self._delay = deque([0.0] * len(self._delay))
        self._t = None

    def update(self) -> Status:
        p = self.percepts
        if p is None:
            return Status.RUNNING
        e = self.evidence
        commanded = 0.0 if self.read(CMD_STOP, False) else float(self.read(CMD_DRIVE, 0.0) or 0.0)
        self._delay.append(commanded)
        in_force = self._delay.popleft()
        if self._t is not None:
            e.travel_in += abs(in_force) / 100.0 * self.profile.max_speed_in_s * (p.t - self._t)
        self._t = p.t
        if p.pitch_deg is not None:
            e.pitch_deg = p.pitch_deg
            e.max_pitch_deg = p.pitch_deg if e.max_pitch_deg is None else max(e.max_pitch_deg, p.pitch_deg)
            e.min_pitch_deg = p.pitch_deg if e.min_pitch_deg is None else min(e.min_pitch_deg, p.pitch_deg)
            if e.travel_at_first_tilt is None and abs(p.pitch_deg) > LEVEL_DEG:
                e.travel_at_first_tilt = e.travel_in
        steps = int(p.step_count)
        if steps < e.steps:
            e.steps_taken_off += e.steps - steps
        e.steps = steps
        if steps >= 1 and e.travel_at_first_step is None:
            e.travel_at_first_step = e.travel_in
        if steps > e.max_steps:
            e.max_steps, e.travel_at_max_steps = steps, e.travel_in
        self.write(EVIDENCE, e)
        self.feedback_message = f"travel {e.travel_in:.0f} in"
        return Status.RUNNING

    def extras(self) -> dict:
        e = self.evidence
        return {"travel_in": e.travel_in, "max_pitch_deg": e.max_pitch_deg, "min_pitch_deg": e.min_pitch_deg}
