"""Condition behaviours: the protocol arbiter's test and the waits that trigger protocol stages.

Waits are RUNNING until their event and SUCCESS on it; the ``Timeout`` decorator the builders put
around each wait (``ipd.trees.decorators``) makes one FAILURE when the robot has stalled.
"""

from __future__ import annotations

import math
import typing

from py_trees.common import Status

from ipd.core.filters import MedianFilter
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.trees.base import (
    CMD_STOP,
    COMPASS,
    COUNTER_STEPS,
    EVIDENCE,
    LEVEL_DEG,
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


SATURATION_MARGIN_DEG = 1.0
"""A reading within this of the inclinometer's limit is at the limit (5 sd of the TCM2 tilt noise)."""
SATURATED_FALL_DEG = 5.0
"""Out of a saturated reading, a fall by this much is the body leaving the stair line: 25 sd of the
TCM2 tilt noise; on the stair line the body rides the nosings as a rigid line and reads steady."""


def pitch_cap_deg(profile: PlatformProfile, deg: float) -> float:
    """A pitch threshold the inclinometer can read: ``deg`` (>= 0), capped just under its range
    (``profile.inclinometer_range_deg``: the TCM2-20 saturates at 20 deg, a flight is 30-40)."""
    return min(deg, profile.inclinometer_range_deg - SATURATION_MARGIN_DEG)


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
        return pitch <= -pitch_cap_deg(self.profile, self.fraction * self.read(STAIR_PITCH, 0.0))


class WaitForApex(_PitchWait):
    """Climbing, the pitch has fallen to ``fraction`` x the highest pitch seen since the wait began:
    the body is tipping onto the landing. The apex is relative to the peak, not to beta, because a
    short flight never pitches the body to beta (a 2-step flight under a 40 in chassis tops out near
    asin(2 rise / 40)); a peak under ``min_peak_deg`` is no climb and triggers nothing. A peak at
    the inclinometer's limit says only that the body was steeper: then the fall out of the saturated
    reading by ``SATURATED_FALL_DEG`` is the tip-over (the body propped on its lowered front tracks
    on the landing reads 12 deg on a 43 deg flight)."""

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
        below = self.fraction * self.peak_deg
        limit = self.profile.inclinometer_range_deg
        if self.peak_deg >= limit - SATURATION_MARGIN_DEG:  # the true peak is unknown, beyond the range
            below = max(below, limit - SATURATED_FALL_DEG)
        return self.peak_deg >= self.min_peak_deg and pitch <= below

    def extras(self) -> dict:
        return {"peak_deg": self.peak_deg}


class WaitForNoseRising(_PitchWait):
    """Descending: once the body has pitched nose down by ``fraction`` x beta (on the stair line),
    the pitch has risen ``rise_deg`` above the lowest seen since: something ahead (the floor, under
    front tracks in line with the stair line) is lifting the nose, and the IR beams with it, off the
    stair line. With the body steeper than the inclinometer's range the trough is the limit and the
    rise shows only once the true pitch is back inside it (the other waits of the stage still end it)."""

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
        on_line = self.trough_deg <= -pitch_cap_deg(self.profile, self.fraction * self.read(STAIR_PITCH, 0.0))
        return on_line and pitch >= self.trough_deg + self.rise_deg

    def extras(self) -> dict:
        return {"trough_deg": self.trough_deg}


class BodyOnStairLine(_PitchWait):
    """Ascending: the body lies on the stair line, by two signals that the lag and the inclinometer's
    range cannot fool together: the pitch reads at least ``fraction`` x beta (capped to what the
    inclinometer can read) and, dead-reckoned since the first step was counted, the rear axle has
    reached nosing 1 (the front beam, ``ir_front_x_in`` ahead of the centre, saw that nosing
    ``ir_front_x_in + chassis_length_in / 2`` of travel ago). Before both, the body is still
    pitching up and front tracks brought in line with the deck would meet the next riser."""

    READS = (PERCEPTS, STAIR_PITCH, EVIDENCE)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS, fraction: float = 0.85) -> None:
        super().__init__(name, profile)
        self.fraction = fraction

    def pitch_reached(self, t: float, pitch: float) -> bool:
        e = self.read(EVIDENCE)
        since = None if e is None else e.travel_since_first_step()
        reach = self.profile.ir_front_x_in + self.profile.chassis_length_in / 2
        tilted = pitch >= pitch_cap_deg(self.profile, self.fraction * self.read(STAIR_PITCH, 0.0))
        return tilted and since is not None and since >= reach


TILT_HOLD_S = 0.5
"""A pitch out of the level band counts as the ground's shape only once it has held this long. The
TCM2's fluid inclinometer reads the direction of the specific force (gravity less acceleration), so
while the speed changes it errs by atan(a / g): a 220 kg robot starting or stopping (the command acts
after the 0.2 s actuation lag, thesis 5, and the belts take a few tenths of a second to reach it)
reads 3-5 deg off its true pitch for 0.1-0.4 s. A riser lifting the nose, or a landing edge dropping
it, holds the pitch out of the band for seconds (a 6 in rise at 20 % of 8 in/s: ~4 s)."""


class Held:
    """Whether a condition has held for ``hold_s`` (reset the moment it does not)."""

    def __init__(self, hold_s: float) -> None:
        self.hold_s = hold_s
        self.since: float | None = None

    def reset(self) -> None:
        self.since = None

    def update(self, t: float, now: bool) -> bool:
        if not now:
            self.since = None
            return False
        self.since = t if self.since is None else self.since
        return t - self.since >= self.hold_s


APPROACH_MAX_IN = 60.0
"""How far the front axle may be from riser 1 (ascend) or the landing edge (descend) when Set
Behavior is given: the thesis's critical length, 1.5 x the 40 in robot length (3.2.3). Beyond it the
robot is in the wrong place, and ``FlightAhead``/``LandingEdgeAhead`` fail."""


def floor_dropped_in(profile: PlatformProfile) -> float:
    """A front-beam reading beyond this is the floor fallen away ahead: the farthest a body within
    the level band can hold the beam above level ground (its rear axle down, the nose lifted by
    ``LEVEL_DEG``, as when a flipper tip rides up nosing 1) plus the end-of-world jump (2.3.1)."""
    lever = profile.ir_front_x_in + profile.chassis_length_in / 2
    return (
        profile.ir_height_in + lever * math.sin(math.radians(LEVEL_DEG)) + profile.stair_counter.eow_jump_in
    )


class FlightAhead(IPDBehaviour):
    """Ascending, before the flight: SUCCESS once a flight is seen (the pitch has risen out of the
    level band for ``TILT_HOLD_S``); FAILURE with the reason if, instead, the ground falls away
    ahead (the front beam reads the floor farther than the end-of-world jump beyond where a body
    within the level band can hold it, or the nose pitches down for ``TILT_HOLD_S``:
    the robot faces down a flight from its top) or ``APPROACH_MAX_IN`` plus the front flipper's reach
    have been dead-reckoned with no rise (no flight ahead). Either failure comes before the body is
    on any flight: at the top, the beam sees the edge ``chassis_length_in / 2 - ir_front_x_in`` behind
    the front axle, long before the centre of mass passes it."""

    READS = (PERCEPTS, EVIDENCE)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        # the front beam through the counter's median (thesis 2.3.1: 3 samples): one GP2D12 spike
        # is not the floor falling away
        self._front = MedianFilter(profile.stair_counter.median_window)
        self.front_in: float | None = None
        self._up, self._down = Held(TILT_HOLD_S), Held(TILT_HOLD_S)

    def initialise(self) -> None:
        self._front.reset()
        self.front_in = None
        self._up.reset()
        self._down.reset()

    def update(self) -> Status:
        p, e = self.percepts, self.read(EVIDENCE)
        if p is None or e is None:
            return Status.RUNNING
        bound = APPROACH_MAX_IN + self.profile.flipper_length_in
        drop = floor_dropped_in(self.profile)
        self.front_in = None if p.ir_front_in is None else self._front.update(p.ir_front_in)
        rising = p.pitch_deg is not None and p.pitch_deg > LEVEL_DEG
        nose_down = self._down.update(p.t, p.pitch_deg is not None and p.pitch_deg < -LEVEL_DEG)
        nose_up = self._up.update(p.t, rising)
        # ``drop`` holds for a body within the level band: a nose lifted out of it lifts the beam
        if (self.front_in is not None and self.front_in > drop and not rising) or nose_down:
            return self.fail(
                f"wrong place: the ground falls away ahead after {e.travel_in:.0f} in (not a foot)"
            )
        # the nose rising is the flight (a step counted alone may be the beam crossing a top edge)
        if nose_up:
            self.feedback_message = f"flight ahead after {e.travel_in:.0f} in"
            return Status.SUCCESS
        if e.travel_in > bound:
            return self.fail(f"wrong place: no flight rises ahead within {bound:.0f} in")
        self.feedback_message = f"looking for the flight: {e.travel_in:.0f} of {bound:.0f} in"
        return Status.RUNNING


class LandingEdgeAhead(IPDBehaviour):
    """Descending, before the edge, the wait that ends the drive to it: SUCCESS on end of world
    (the landing edge, thesis 2.3.1, 3.2.7) with the floor fallen away under the front beam
    (``floor_dropped_in``); FAILURE with the reason if the nose pitches up out of the level band
    for ``TILT_HOLD_S``
    (the tracks are climbing: the robot faces up a flight from its foot), or if the front beam has
    dead-reckoned ``APPROACH_MAX_IN`` plus its lag behind the front axle (``chassis_length_in / 2 -
    ir_front_x_in``) with no edge (no landing edge ahead): the robot stops with its centre of mass
    on the landing."""

    READS = (PERCEPTS, EVIDENCE)

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name, profile)
        self._up = Held(TILT_HOLD_S)

    def initialise(self) -> None:
        self._up.reset()

    def update(self) -> Status:
        p, e = self.percepts, self.read(EVIDENCE)
        if p is None or e is None:
            return Status.RUNNING
        bound = APPROACH_MAX_IN + self.profile.chassis_length_in / 2 - self.profile.ir_front_x_in
        # the nose rising comes first: lifted by a riser, the front beam reads a jump too
        rising = p.pitch_deg is not None and p.pitch_deg > LEVEL_DEG
        if self._up.update(p.t, rising):
            return self.fail(
                f"wrong place: the ground rises ahead after {e.travel_in:.0f} in (not a landing)"
            )
        far = p.ir_front_in is not None and p.ir_front_in > floor_dropped_in(self.profile)
        if p.end_of_world and far and not rising:  # a nose lifted out of the band lifts the beam
            self.feedback_message = f"landing edge after {e.travel_in:.0f} in"
            return Status.SUCCESS
        if e.travel_in > bound:
            return self.fail(f"wrong place: no landing edge within {bound:.0f} in")
        self.feedback_message = f"looking for the edge: {e.travel_in:.0f} of {bound:.0f} in"
        return Status.RUNNING


TRAVEL_TOLERANCE_STEPS = 0.5
"""The travel between the first and the last step counted must be within half a step length of
(N - 1) step lengths: a miscounted step is a whole step length off, so half a step tells the two
apart (dead reckoning through the lag model is within 0.15 step of it on the kinematic world's
flights). Gravity only slides the robot down the flight, and commanded travel cannot see a slide:
climbing, a slide adds travel without progress, so the upper bound holds only while the count never
went down, and then widened by the belts' slip (``CLIMB_SLIP_MAX``); descending, a slide makes way
without travel, so only the upper bound holds."""
WHOLE_INCH_IN = 0.5
"""Set Behavior carries rise and run in whole inches (thesis table 3-4): the flight's true rise and
run are each within this of them, the same on every step, so the travel between the first and the
N-th step lies between (N - 1) steps of the shortest and of the longest step they allow (on long
flights that range, not the dead reckoning, is what limits the check)."""
CLIMB_SLIP_MAX = 0.5
"""Climbing, the belts slip on the nosings (10-30 % for a moment over each, more on a wet tread), and
commanded travel cannot see it: the travel may exceed the climb's by this fraction of itself before
it disagrees. Half the travel lost is the track-slip limit of docs/physics_world.md: beyond it the
tracks have lost traction, not climbed."""
PEAK_FRACTION = 0.5
"""The pitch must have reached half the pitch the flight gives the body (capped to the
inclinometer's range): a 2-step flight tops out at 14-17 deg, a long one at beta."""


def expected_body_pitch_deg(steps: int, rise_in: float, pitch_deg: float, profile: PlatformProfile) -> float:
    """The largest pitch the flight gives the body: beta once the chassis lies on the stair line;
    on a flight that rises less than the chassis is long, asin(total rise / chassis length)."""
    total_rise = steps * rise_in
    spanned = math.degrees(math.asin(min(1.0, total_rise / profile.chassis_length_in)))
    return min(pitch_deg, spanned)


class EvidenceAgrees(IPDBehaviour):
    """The last node of a protocol: SUCCESS only if every piece of evidence agrees that the flight
    was climbed (``direction`` +1) or descended (-1): the count is N; the pitch went to the flight's
    (``PEAK_FRACTION`` of ``expected_body_pitch_deg``, capped to the inclinometer's range) and came
    back (level, ``LEVEL_DEG``); the travel between the first and the N-th step matches (N - 1) step
    lengths (``TRAVEL_TOLERANCE_STEPS``, with the whole-inch rise and run's ``WHOLE_INCH_IN``; climbing,
    the belts' slip ``CLIMB_SLIP_MAX``). Otherwise FAILURE naming what disagreed, with a stop. The
    level is read as it holds for ``TILT_HOLD_S`` within ``settle_s`` of the stop (RUNNING meanwhile)."""

    READS = (PERCEPTS, EVIDENCE, COUNTER_STEPS, STAIR_STEPS, STAIR_PITCH)
    WRITES = (CMD_STOP,)

    def __init__(
        self, name: str, direction: int, params: StairParams, profile: PlatformProfile = ANDROS
    ) -> None:
        super().__init__(name, profile)
        self.direction = direction
        self.params = params
        self.step_length_in: float | None = None
        self.travel_between_in: float | None = None
        self._level = Held(TILT_HOLD_S)
        self._t0: float | None = None

    def initialise(self) -> None:
        self._level.reset()
        self._t0 = None

    def settle_s(self) -> float:
        """How long the body may take to read level after the stop: the stop acts within the 5 Hz
        link's sample period plus the actuation lag (thesis 2.1, 5), the deceleration tilts the
        inclinometer for up to ``TILT_HOLD_S``, and then the level reading must hold ``TILT_HOLD_S``."""
        p = self.profile
        return 1.0 / p.link_rate_hz + p.actuation_lag_s + 2 * TILT_HOLD_S

    def update(self) -> Status:
        p, e = self.percepts, self.read(EVIDENCE)
        steps, beta = self.read(STAIR_STEPS), self.read(STAIR_PITCH)
        if p is None or e is None or steps is None or beta is None:
            return self._refuse("no evidence recorded")
        counted = self.read(COUNTER_STEPS, 0)
        if counted != steps:
            return self._refuse(f"count {counted} is not the flight's {steps} steps")
        body = expected_body_pitch_deg(steps, self.params.rise_in, beta, self.profile)
        want = pitch_cap_deg(self.profile, PEAK_FRACTION * body)
        seen = e.max_pitch_deg if self.direction > 0 else e.min_pitch_deg
        if seen is None or self.direction * seen < want:
            return self._refuse(
                f"the pitch never reached the flight's: {seen} deg, wanted {self.direction * want:+.1f}"
            )
        # level: the reading must hold in the band, once the stop's deceleration has left the
        # inclinometer (it reads the specific force: TILT_HOLD_S)
        self._t0 = p.t if self._t0 is None else self._t0
        if not self._level.update(p.t, p.pitch_deg is not None and abs(p.pitch_deg) <= LEVEL_DEG):
            if p.t - self._t0 < self.settle_s():
                self.feedback_message = f"waiting for a level reading: pitch {p.pitch_deg} deg"
                return Status.RUNNING
            return self._refuse(f"the body is not level at the end: pitch {p.pitch_deg} deg")
        self.step_length_in = self.params.step_length_in
        if steps > 1 and e.travel_at_first_step is not None and e.travel_at_max_steps is not None:
            between = e.travel_at_max_steps - e.travel_at_first_step
            self.travel_between_in = between
            rise, run, tol = (
                self.params.rise_in,
                self.params.run_in,
                TRAVEL_TOLERANCE_STEPS * self.step_length_in,
            )
            r = WHOLE_INCH_IN
            slip = CLIMB_SLIP_MAX if self.direction > 0 else 0.0
            least = (steps - 1) * math.hypot(max(rise - r, 0.0), max(run - r, 0.0)) - tol
            most = ((steps - 1) * math.hypot(rise + r, run + r) + tol) / (1.0 - slip)
            short, long = between < least, between > most
            # gravity only slides the robot down: climbing, a slide adds travel (the tracks turn
            # without progress), so only "short" is certain and "long" counts without a slide back;
            # descending, a slide makes way without travel, so only "long" is certain
            if (short and self.direction > 0) or (long and (self.direction < 0 or e.steps_taken_off == 0)):
                why = f"travel {between:.0f} in from step 1 to step {steps}, not {least:.0f}-{most:.0f} in"
                if long and slip:
                    why += f" (with {slip:.0%} slip)"
                return self._refuse(why)
        self.feedback_message = f"evidence agrees: {steps} steps, peak {seen:+.1f} deg, level"
        return Status.SUCCESS

    def _refuse(self, why: str) -> Status:
        self.write(CMD_STOP, True)
        return self.fail(f"evidence disagrees: {why}")

    def extras(self) -> dict:
        return {"travel_between_in": self.travel_between_in, "step_length_in": self.step_length_in}
