"""The guards that run beside the protocol in a ``Parallel`` (thesis 3.2.3, fig. 3-4): the skew
alignment guard and the stair counter guard. A guard never succeeds: it is RUNNING while all is well
and FAILURE when the behaviour must end, which fails the parallel and so the behaviour."""

from __future__ import annotations

from py_trees.common import Status

from ipd.core.fuzzy import SkewVerdict, heading_error_deg, skew_verdict
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.trees.base import (
    CMD_SKEW_TURN,
    CMD_STOP,
    COMPASS,
    COUNTER_STEPS,
    IR,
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
