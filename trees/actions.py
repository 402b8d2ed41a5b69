"""Action behaviours: compute stair geometry, align platform, move a flipper, drive, stop.

Each action writes only its own command key (``ipd.trees.base``) and zeroes it in ``terminate``, so a
halted or pre-empted action leaves nothing moving.
"""

from __future__ import annotations

from py_trees.common import Status

from ipd.core.fuzzy import heading_error_deg
from ipd.core.halting import heading_halt, track_halt
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams, choose_protocol
from ipd.trees.base import (
    CMD_DRIVE,
    CMD_FRONT,
    CMD_REAR,
    CMD_SKEW_TURN,
    CMD_TURN,
    COMPASS,
    DWT,
    PERCEPTS,
    STAIR_CRITICAL,
    STAIR_HEADING,
    STAIR_LENGTH,
    STAIR_PITCH,
    STAIR_PROTOCOL,
    STAIR_STEPS,
    TRACK_KEYS,
    IPDBehaviour,
    is_stale,
)


class ComputeStairGeometry(IPDBehaviour):
    """Stair length L, pitch beta and the critical length from the Set Behavior parameters
    (thesis 3.2.3, fig. 3-5; critical length = 1.5 x robot length, 3.2.3) and the protocol they call
    for. Succeeds at once; fails on parameters that describe no flight."""

    READS = ()
    WRITES = (STAIR_HEADING, STAIR_STEPS, STAIR_LENGTH, STAIR_PITCH, STAIR_CRITICAL, STAIR_PROTOCOL)

    def __init__(self, name: str, params: StairParams, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        self.params = params

    def update(self) -> Status:
        p = self.params
        problem = p.problem()
        if problem:
            return self.fail(f"no flight: {problem}")
        self.write(STAIR_HEADING, p.heading_deg % 360.0)
        self.write(STAIR_STEPS, p.steps)
        self.write(STAIR_LENGTH, p.length_in)
        self.write(STAIR_PITCH, p.pitch_deg)
        self.write(STAIR_CRITICAL, self.profile.critical_length_in)
        self.write(STAIR_PROTOCOL, choose_protocol(p, self.profile))
        crit = self.profile.critical_length_in
        self.feedback_message = f"L={p.length_in:.1f} in beta={p.pitch_deg:.1f} deg critical={crit:.1f}"
        return Status.SUCCESS


class AlignPlatform(IPDBehaviour):
    """Align the platform with the stair heading (thesis 3.2.3): the fuzzy turn-speed table, the
    shortest way round, done within +-4 deg. Fails if the compass is silent (a ``Timeout`` bounds
    the wait for a first heading and the turn, ``builders.ALIGN_TIMEOUT_S``)."""

    READS = (PERCEPTS, STAIR_HEADING)
    WRITES = (CMD_TURN,)

    def __init__(
        self,
        name: str,
        profile: PlatformProfile = ANDROS,
        controller: str = "predictive",
    ) -> None:
        super().__init__(name, profile)
        self.controller = controller
        self.halt = heading_halt(profile, controller)
        self.error_deg: float | None = None

    def initialise(self) -> None:
        self.halt.reset()

    def update(self) -> Status:
        p = self.percepts
        target = self.read(STAIR_HEADING)
        if p is None or target is None:
            return self.fail("no percepts or stair heading")
        if is_stale(p, COMPASS):
            self.write(CMD_TURN, 0.0)
            return self.fail("compass silent")
        if p.heading_deg is None:  # the heading median warming up: wait, still
            self.write(CMD_TURN, 0.0)
            self.feedback_message = "waiting for the compass"
            return Status.RUNNING
        self.error_deg = heading_error_deg(target, p.heading_deg)
        pct, done = self.halt.step(p.t, self.error_deg)
        self.write(CMD_TURN, pct)
        self.feedback_message = f"error {self.error_deg:+.1f} deg turn {pct:+.0f} %"
        return Status.SUCCESS if done else Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.bb is not None:
            self.write(CMD_TURN, 0.0)

    def extras(self) -> dict:
        return {"error_deg": self.error_deg, "controller": self.controller}


class MoveFlipper(IPDBehaviour):
    """Move one flipper (front = aux 5, rear = aux 6) to an angle: the three fuzzy sets below /
    around / above, +-1 deg (thesis 3.2.3, fig. 3-3). The target is a number of degrees or a named
    pose of the profile derived from beta (``FlipperPoses``). Fails if the track sensor is silent or
    the target is outside the mechanical range (a ``Timeout`` bounds the move)."""

    READS = (PERCEPTS, STAIR_PITCH)

    def __init__(
        self,
        name: str,
        track: str,
        target: float | str,
        profile: PlatformProfile = ANDROS,
        controller: str = "predictive",
    ) -> None:
        if track not in TRACK_KEYS:
            raise ValueError(f"track must be 'front' or 'rear', not {track!r}")
        self.WRITES = (TRACK_KEYS[track],)
        super().__init__(name, profile)
        self.track = track
        self.key = TRACK_KEYS[track]
        self.target = target
        self.controller = controller
        self.halt = track_halt(profile, controller)
        self.target_deg: float | None = None
        self.angle_deg: float | None = None

    def resolve_target(self) -> float | None:
        if isinstance(self.target, str):
            beta = self.read(STAIR_PITCH)
            return None if beta is None else self.profile.flipper_poses.angle_deg(self.target, beta)
        return float(self.target)

    def initialise(self) -> None:
        self.halt.reset()
        self.target_deg = self.resolve_target()

    def update(self) -> Status:
        p = self.percepts
        if self.target_deg is None:
            return self.fail(f"pose {self.target!r} needs the stair pitch")
        lo, hi = self.profile.flipper_min_deg, self.profile.flipper_max_deg
        if not lo <= self.target_deg <= hi:
            return self.fail(f"target {self.target_deg:.1f} outside {lo:.0f}..{hi:.0f} deg")
        angle = None if p is None else (p.track_front_deg if self.track == "front" else p.track_rear_deg)
        if p is None or is_stale(p, DWT):
            self.write(self.key, 0.0)
            return self.fail(f"{self.track} track sensor silent")
        if angle is None:  # no reading yet: wait, still (the Timeout around the move bounds it)
            self.write(self.key, 0.0)
            self.feedback_message = f"waiting for the {self.track} track angle"
            return Status.RUNNING
        self.angle_deg = angle
        pct, done = self.halt.step(p.t, self.target_deg - angle)
        self.write(self.key, pct)
        self.feedback_message = f"{angle:.1f} -> {self.target_deg:.1f} deg rate {pct:+.0f} %"
        return Status.SUCCESS if done else Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.bb is not None:
            self.write(self.key, 0.0)

    def extras(self) -> dict:
        return {"track": self.track, "target_deg": self.target_deg, "angle_deg": self.angle_deg}


class Drive(IPDBehaviour):
    """Drive at a propulsive linear X percent (thesis 3.2.4-3.2.7: "the Andros is started up the
    staircase", "moved off and away"). Without ``distance_in`` it runs until pre-empted (a stage's
    parallel ends it); with one it succeeds once that distance is dead-reckoned from the commanded
    speed, which bounds its time too (a stuck robot's dead reckoning still advances)."""

    READS = (PERCEPTS,)
    WRITES = (CMD_DRIVE,)

    def __init__(
        self,
        name: str,
        linear_pct: float,
        profile: PlatformProfile = ANDROS,
        distance_in: float | None = None,
    ) -> None:
        super().__init__(name, profile)
        self.linear_pct = linear_pct
        self.distance_in = distance_in
        self.t0: float | None = None
        self.travelled_in = 0.0

    def initialise(self) -> None:
        self.t0 = None
        self.travelled_in = 0.0

    def update(self) -> Status:
        p = self.percepts
        if p is None:
            return self.fail("no percepts")
        self.t0 = p.t if self.t0 is None else self.t0
        elapsed = p.t - self.t0
        self.travelled_in = elapsed * abs(self.linear_pct) / 100.0 * self.profile.max_speed_in_s
        if self.distance_in is not None and self.travelled_in >= self.distance_in:
            self.write(CMD_DRIVE, 0.0)
            return Status.SUCCESS
        self.write(CMD_DRIVE, self.linear_pct)
        self.feedback_message = f"{self.linear_pct:+.0f} % ({self.travelled_in:.0f} in)"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.bb is not None:
            self.write(CMD_DRIVE, 0.0)

    def extras(self) -> dict:
        return {"linear_pct": self.linear_pct, "travelled_in": round(self.travelled_in, 2)}


class StopRobot(IPDBehaviour):
    """Stop every motion (the end of each protocol, thesis 3.2.4-3.2.7) and wait out the actuation
    lag so the behaviour ends with the robot still. Running while it waits, then success."""

    READS = (PERCEPTS,)
    WRITES = (CMD_DRIVE, CMD_TURN, CMD_SKEW_TURN, CMD_FRONT, CMD_REAR)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS, settle_s: float | None = None) -> None:
        super().__init__(name, profile)
        self.settle_s = profile.actuation_lag_s + 2 * profile.tick_s if settle_s is None else settle_s
        self.t0: float | None = None

    def initialise(self) -> None:
        self.t0 = None

    def update(self) -> Status:
        for key in self.WRITES:
            self.write(key, 0.0)
        p = self.percepts
        t = 0.0 if p is None else p.t
        self.t0 = t if self.t0 is None else self.t0
        if t - self.t0 >= self.settle_s:
            return Status.SUCCESS
        self.feedback_message = "settling"
        return Status.RUNNING
