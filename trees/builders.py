"""Tree builders: plain functions that return a root, so each branch can be built and tested alone.

Set Behavior (thesis fig. 3-4)::

    Sequence "Set Behavior 1: ascend"
      ComputeStairGeometry "Compute stair geometry"
      AlignPlatform "Align platform"
      Parallel "Stair task" (succeeds when the arbiter does; any failure fails it)
        SkewAlignmentGuard "Skew alignment guard"
        StairCounterGuard "Stair counter guard"
        Selector "Protocol arbiter"
          Sequence "Ascend protocol 1": IsProtocol(1), stages...
          Sequence "Ascend protocol 2": IsProtocol(2), stages...

Each protocol stage is a ``Stage`` (a Parallel carrying its number and name, for Report Behavior
parameter 6): its actions (drive, flipper moves) and the wait that ends it (SPEC.md section 5).
"""

from __future__ import annotations

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import ParallelPolicy

from ipd.core.halting import CONTROLLERS
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.trees.actions import AlignPlatform, ComputeStairGeometry, Drive, MoveFlipper, StopRobot
from ipd.trees.conditions import (
    APPROACH_MAX_IN,
    BodyOnStairLine,
    EvidenceAgrees,
    FlightAhead,
    IsProtocol,
    LandingEdgeAhead,
    WaitForApex,
    WaitForLevel,
    WaitForNoseDown,
    WaitForNoseRising,
    WaitForSteps,
)
from ipd.trees.decorators import Timeout
from ipd.trees.guards import EvidenceGuard, SkewAlignmentGuard, StairCounterGuard

ASCEND_PCT = 40.0
"""Drive speed on the flight, percent of propulsive linear X (engineering choice: 3.2 in/s)."""
DESCEND_PCT = 30.0
EDGE_PCT = 20.0
"""Creep towards the landing edge so the end of world stops the robot before it tips."""
CATCH_PCT = 20.0
"""Ascending over the apex at half speed, so the front tracks are down before the centre of mass
passes the edge even on a 2-step flight, where the last step is counted only ~13 in before it and
the front tracks still stand at beta (ascend protocol 1): 80 deg at 20 deg/s is 4 s, 6.4 in at 20 %."""
OVER_EDGE_IN = 6.0
"""Descend protocol 1: drive the centre of mass this far past the landing edge (beyond the front IR
beam's lead) before the front tracks rise, so the body already rests on the lowered front tracks."""
D1_NOSE_DOWN_FRACTION = 0.3
"""Descend protocol 1: nose down by this fraction of beta = tipped onto the flight (a short flight
tips the body less than beta: 2 steps span landing edge to floor)."""
ON_LINE_FRACTION = 0.85
FLOOR_RISE_DEG = 2.0
"""Descend protocol 2, stage 4's fallback when the count lags: once the body lies on the stair line
(nose down by at least ``ON_LINE_FRACTION`` x beta), a rise of the pitch by ``FLOOR_RISE_DEG`` above
its lowest is the tips of the front tracks, in line with the stair line, propping the nose on the
floor. With a 16 in flipper and a 11-15 in step hypotenuse that happens when the front axle is
1-5 in from the last nosing, i.e. before the front beam (6 in behind the axle) is over it; the
nose then lifts the beams off the stair line and the last nosing is seen from 7-10 in instead of
4, and the count ends short (docs/CAMPAIGN.md, history). 2 deg is 10 sd of the TCM2 tilt noise
(``SimNoise.tilt_sd_deg``); the pitch on the stair line is steady (rigid body on the nosings)."""
ALIGN_TIMEOUT_S = 60.0
"""Align platform: a half turn (180 deg) at the profile's 30 deg/s is 6 s at full rate; the fuzzy
table slows the turn near the heading, so this bounds a stalled turn or a compass that never warms up."""
FLIPPER_TIMEOUT_S = 20.0
"""A flipper move: its whole mechanical range (-65..85 deg, thesis 2.1) at 20 deg/s is 7.5 s; the
fuzzy sets slow the last degrees, so this bounds a jammed flipper or a silent track sensor."""
TIME_MARGIN = 2.0
"""A wait on the flight times out after twice the time the whole way takes at its stage's speed:
room for a back slide and its re-climb, the skew guard's corrections and the halts of the flippers."""


def flight_wait_s(params: StairParams, pct: float, profile: PlatformProfile = ANDROS) -> float:
    """The timeout of a wait on the flight: ``TIME_MARGIN`` x the time to drive, at ``pct`` of the
    profile's top speed, the whole way a behaviour can take: the approach (``APPROACH_MAX_IN``), the
    flight (L along the stair line), the chassis and a flipper past its end, and the clear drive. It
    grows with the flight: a 2-step flight at 20 % gets 4 minutes, 200 steps at 40 % 29 minutes."""
    way = (
        APPROACH_MAX_IN + params.length_in + profile.chassis_length_in + profile.flipper_length_in + CLEAR_IN
    )
    return TIME_MARGIN * way / (pct / 100.0 * profile.max_speed_in_s)


CLEAR_IN = 40.0
"""Drive this far past the level point: half the chassis plus a flipper plus 4 in, so the whole body,
flipper tips included, is off the flight (on the landing or the floor)."""


class Stage(py_trees.composites.Parallel):
    """One protocol stage: its actions in parallel, ended by ``until`` (or when all actions succeed)."""

    def __init__(self, number: int, name: str, children: list[Behaviour], until: Behaviour | None = None):
        policy = (
            ParallelPolicy.SuccessOnSelected([until], synchronise=True)
            if until is not None
            else ParallelPolicy.SuccessOnAll(synchronise=True)
        )
        super().__init__(name, policy, children)
        self.stage_number = number
        self.stage_name = name


def _check(controller: str) -> None:
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r} (expected one of {', '.join(CONTROLLERS)})")


def _timed(node: Behaviour, duration_s: float) -> Timeout:
    return Timeout(node, duration_s)


def _flip(tag: str, track: str, pose: str, profile: PlatformProfile, controller: str) -> Timeout:
    name = f"{tag} {track} tracks {pose.replace('_', ' ')}"
    return _timed(MoveFlipper(name, track, pose, profile, controller), FLIPPER_TIMEOUT_S)


def ascend_protocol_1(
    params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """Ascend protocol 1 (thesis 3.2.4): front tracks to beta; drive up past the last step onto the
    landing (with the catch over the apex of ``_over_the_apex``); failing early if no flight rises
    ahead (``FlightAhead``), and at the end only if the evidence disagrees (``EvidenceAgrees``)."""
    t = "A1"
    front_beta = _flip(t, "front", "aligned_with_beta", profile, controller)
    up = [_last_step(t, params, profile)]
    return py_trees.composites.Sequence(
        "Ascend protocol 1",
        memory=True,
        children=[
            IsProtocol(f"{t} protocol 1?", 1, profile),
            Stage(1, f"{t}.1 front tracks aligned with beta", [front_beta]),
            _drive_until(
                t, 2, "drive up to the last step", ASCEND_PCT, profile, up, [_flight_ahead(t, profile)]
            ),
            *_over_the_apex(t, 3, params, profile, controller),
            _clear(t, 5, "clear of the edge", ASCEND_PCT, profile),
            Stage(6, f"{t}.6 stop", [StopRobot(f"{t} stop", profile)]),
            EvidenceAgrees(f"{t} evidence agrees", 1, params, profile),
        ],
    )


def ascend_protocol_2(
    params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """Ascend protocol 2 (thesis 3.2.5): front tracks to beta and rear parallel to the ground; drive up;
    after 2 steps, once the body lies on the stair line (``BodyOnStairLine``: pitch and travel, not the
    count alone, which comes while the body still pitches up), front tracks parallel with the stair
    line; at the last step front tracks down to catch the robot over the apex."""
    t = "A2"
    prepare = [
        _flip(t, "front", "aligned_with_beta", profile, controller),
        _flip(t, "rear", "parallel_to_ground", profile, controller),
    ]
    wait = flight_wait_s(params, ASCEND_PCT, profile)
    two_steps = py_trees.composites.Sequence(
        f"{t}.2 until",
        True,
        [
            _timed(WaitForSteps(f"{t} two steps", count=2, profile=profile), wait),
            _any(
                f"{t}.2 on the stair line",
                [
                    _timed(BodyOnStairLine(f"{t} body on the stair line", profile), wait),
                    _last_step(f"{t}.2", params, profile),
                ],
            ),
        ],
    )
    in_line = [_flip(t, "front", "parallel_with_stair_line", profile, controller)]
    return py_trees.composites.Sequence(
        "Ascend protocol 2",
        memory=True,
        children=[
            IsProtocol(f"{t} protocol 2?", 2, profile),
            Stage(1, f"{t}.1 front tracks to beta, rear parallel to the ground", prepare),
            _drive_until(
                t, 2, "drive up two steps", ASCEND_PCT, profile, [two_steps], [_flight_ahead(t, profile)]
            ),
            _drive_until(
                t,
                3,
                "front tracks parallel with the stair line",
                ASCEND_PCT,
                profile,
                [_last_step(t, params, profile)],
                in_line,
            ),
            *_over_the_apex(t, 4, params, profile, controller),
            _clear(t, 6, "clear of the edge", ASCEND_PCT, profile),
            Stage(7, f"{t}.7 stop", [StopRobot(f"{t} stop", profile)]),
            EvidenceAgrees(f"{t} evidence agrees", 1, params, profile),
        ],
    )


def descend_protocol_1(
    params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """Descend protocol 1 (thesis 3.2.6): drive to the edge; front tracks down to catch; drive over the
    edge with the front tracks parallel to the ground; on the floor, drive away.

    Triggers are what the controller perceives: the edge by end of world; "over the edge" by the
    distance dead-reckoned from the commanded speed (the centre of mass past the edge: the front IR
    beam's lead ``ir_front_x_in`` plus ``OVER_EDGE_IN``), because on a short flight the lowered
    flippers hold the body up and its pitch says nothing (2 steps: ~4 deg); "on the floor" by the
    compass, nose down then level."""
    t = "D1"
    catch = [
        _flip(t, "front", "down_to_catch", profile, controller),
        _flip(t, "rear", "rear_down_to_rotate", profile, controller),
    ]
    level = [
        _flip(t, "front", "parallel_to_ground_on_flight", profile, controller),
        _flip(t, "rear", "rear_clear_of_the_flight", profile, controller),
    ]
    over = Drive(f"{t} over the edge", DESCEND_PCT, profile, distance_in=profile.ir_front_x_in + OVER_EDGE_IN)
    return py_trees.composites.Sequence(
        "Descend protocol 1",
        memory=True,
        children=[
            IsProtocol(f"{t} protocol 1?", 1, profile),
            _drive_until(t, 1, "drive to the edge", EDGE_PCT, profile, [_edge(t, params, profile)]),
            Stage(2, f"{t}.2 front tracks down to catch, rear tracks down to rotate", catch),
            Stage(3, f"{t}.3 drive over the edge", [over], until=over),
            _drive_until(
                t, 4, "front tracks parallel to the ground, onto the floor", DESCEND_PCT, profile,
                [_level(t, "floor", params, DESCEND_PCT, profile)], level, finish_actions=True,
            ),
            _clear(t, 5, "drive away", DESCEND_PCT, profile),
            Stage(6, f"{t}.6 stop", [StopRobot(f"{t} stop", profile)]),
            EvidenceAgrees(f"{t} evidence agrees", -1, params, profile),
        ],
    )  # fmt: skip


def descend_protocol_2(
    params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """Descend protocol 2 (thesis 3.2.7): drive to the edge (end of world); front tracks down to catch
    and rear tracks down to rotate onto the stair plane; forward until the main tracks are on the
    stairs; rear tracks horizontal; down to the third to last step; front tracks parallel to the
    ground; drive off and away."""
    t = "D2"
    wait = flight_wait_s(params, DESCEND_PCT, profile)
    catch = [
        _flip(t, "front", "down_to_catch", profile, controller),
        _flip(t, "rear", "rear_down_to_rotate", profile, controller),
    ]
    # on the flight: by the compass, or at the latest once the whole contact line is past the edge
    on_flight = _any(
        f"{t}.3 until",
        [
            _timed(WaitForNoseDown(f"{t} on the flight", profile), wait),
            Drive(
                f"{t}.3 drive",
                DESCEND_PCT,
                profile,
                distance_in=profile.ir_front_x_in + profile.chassis_length_in / 2,
            ),
        ],
    )
    # the count; or, if the counter fell behind, the front tracks meeting the floor (in line with the
    # stair line they reach it before the front beam is over the last nosing, and would lift the
    # beams off the stair line: FLOOR_RISE_DEG); or the floor: a stage must never wait for ever
    third_to_last = _any(
        f"{t}.4 until",
        [
            _timed(WaitForSteps(f"{t} third to last step", from_end=2, profile=profile), wait),
            _timed(
                WaitForNoseRising(
                    f"{t} front tracks meet the floor", profile, ON_LINE_FRACTION, FLOOR_RISE_DEG
                ),
                wait,
            ),
            _level(t, "floor early", params, DESCEND_PCT, profile),
        ],
    )
    on_the_flight = [
        _flip(t, "rear", "rear_horizontal", profile, controller),
        _flip(t, "front", "parallel_with_stair_line", profile, controller),
    ]
    front_level = [
        _flip(t, "front", "parallel_to_ground_on_flight", profile, controller),
        _flip(t, "rear", "rear_clear_of_the_flight", profile, controller),
    ]
    return py_trees.composites.Sequence(
        "Descend protocol 2",
        memory=True,
        children=[
            IsProtocol(f"{t} protocol 2?", 2, profile),
            _drive_until(t, 1, "drive to the edge", EDGE_PCT, profile, [_edge(t, params, profile)]),
            Stage(2, f"{t}.2 front tracks down to catch, rear tracks down to rotate", catch),
            Stage(3, f"{t}.3 forward until the main tracks are on the stairs", [on_flight], until=on_flight),
            _drive_until(
                t, 4, "rear tracks horizontal, down to the third to last step", DESCEND_PCT, profile,
                [third_to_last], on_the_flight, finish_actions=True,
            ),
            _drive_until(
                t, 5, "front tracks parallel to the ground, onto the floor", DESCEND_PCT, profile,
                [_level(t, "floor", params, DESCEND_PCT, profile)], front_level, finish_actions=True,
            ),
            _clear(t, 6, "drive off and away", DESCEND_PCT, profile),
            Stage(7, f"{t}.7 stop", [StopRobot(f"{t} stop", profile)]),
            EvidenceAgrees(f"{t} evidence agrees", -1, params, profile),
        ],
    )  # fmt: skip


def _any(name: str, children: list[Behaviour]) -> py_trees.composites.Parallel:
    """Succeeds as soon as one child does (the others are stopped): "whichever comes first"."""
    return py_trees.composites.Parallel(name, ParallelPolicy.SuccessOnOne(), children)


def _edge(tag: str, params: StairParams, profile: PlatformProfile) -> Timeout:
    edge = LandingEdgeAhead(f"{tag} end of world", profile)
    return _timed(edge, flight_wait_s(params, EDGE_PCT, profile))


def _flight_ahead(tag: str, profile: PlatformProfile) -> FlightAhead:
    return FlightAhead(f"{tag} flight ahead", profile)


def _last_step(tag: str, params: StairParams, profile: PlatformProfile) -> Timeout:
    wait = flight_wait_s(params, ASCEND_PCT, profile)
    return _timed(WaitForSteps(f"{tag} last step", from_end=0, profile=profile), wait)


def _level(tag: str, where: str, params: StairParams, pct: float, profile: PlatformProfile) -> Timeout:
    return _timed(WaitForLevel(f"{tag} level on the {where}", profile), flight_wait_s(params, pct, profile))


def _clear(tag: str, number: int, what: str, pct: float, profile: PlatformProfile) -> Stage:
    return Stage(
        number, f"{tag}.{number} {what}", [Drive(f"{tag} {what}", pct, profile, distance_in=CLEAR_IN)]
    )


def _over_the_apex(
    tag: str, number: int, params: StairParams, profile: PlatformProfile, controller: str
) -> list[Behaviour]:
    """Front tracks down to catch the robot as it passes the apex (thesis 3.2.5, fig. 3-7c), then,
    beyond the thesis, front tracks back parallel to the ground once the body tips onto the landing,
    so that it does not stand propped on its flipper tips."""
    over = _timed(
        WaitForApex(f"{tag} over the apex", profile, fraction=0.5), flight_wait_s(params, CATCH_PCT, profile)
    )
    catch = [_flip(tag, "front", "down_to_catch", profile, controller)]
    flat = [_flip(tag, "front", "parallel_to_ground", profile, controller)]
    return [
        _drive_until(tag, number, "front tracks down to catch over the apex", CATCH_PCT, profile,
                     [over], catch),
        _drive_until(
            tag, number + 1, "front tracks parallel to the ground on the landing", ASCEND_PCT, profile,
            [_level(tag, "landing", params, ASCEND_PCT, profile)], flat, finish_actions=True,
        ),
    ]  # fmt: skip


def _drive_until(
    tag: str,
    number: int,
    what: str,
    pct: float,
    profile: PlatformProfile,
    waits: list[Behaviour],
    actions: list[Behaviour] = (),  # type: ignore[assignment]
    finish_actions: bool = False,
) -> Stage:
    """A stage that drives (plus ``actions``) until its waits have happened, in order, and, with
    ``finish_actions``, its actions have finished too (else the stage's end cuts them short)."""
    until = (
        waits[0] if len(waits) == 1 else py_trees.composites.Sequence(f"{tag}.{number} until", True, waits)
    )
    drive = Drive(f"{tag}.{number} drive", pct, profile)
    stage = Stage(number, f"{tag}.{number} {what}", [drive, *actions, until], until=until)
    if finish_actions:
        stage.policy = ParallelPolicy.SuccessOnSelected([*actions, until], synchronise=True)
    return stage


def opening_sequence(params: StairParams, profile: PlatformProfile, controller: str) -> list[Behaviour]:
    """Steps 1-2 of fig. 3-4: stair geometry, then align platform."""
    return [
        ComputeStairGeometry("Compute stair geometry", params, profile),
        _timed(AlignPlatform("Align platform", profile, controller), ALIGN_TIMEOUT_S),
    ]


def stair_task(protocols: list[Behaviour], profile: PlatformProfile) -> py_trees.composites.Parallel:
    """Steps 3-6 of fig. 3-4: the two guards beside the protocol arbiter; the arbiter's success ends
    the parallel, any guard's failure fails it."""
    arbiter = py_trees.composites.Selector("Protocol arbiter", memory=True, children=protocols)
    return py_trees.composites.Parallel(
        "Stair task",
        ParallelPolicy.SuccessOnSelected([arbiter], synchronise=False),
        [
            SkewAlignmentGuard("Skew alignment guard", profile),
            StairCounterGuard("Stair counter guard", profile),
            EvidenceGuard("Evidence guard", profile),
            arbiter,
        ],
    )


def ascend_tree(
    params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """Set Behavior 1: stair ascent (thesis 3.2.2-3.2.5)."""
    _check(controller)
    protocols = [
        ascend_protocol_1(params, profile, controller),
        ascend_protocol_2(params, profile, controller),
    ]
    return py_trees.composites.Sequence(
        "Set Behavior 1: ascend",
        memory=True,
        children=[*opening_sequence(params, profile, controller), stair_task(protocols, profile)],
    )


def descend_tree(
    params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """Set Behavior 2: stair descent (thesis 3.2.2, 3.2.3, 3.2.6, 3.2.7)."""
    _check(controller)
    protocols = [
        descend_protocol_1(params, profile, controller),
        descend_protocol_2(params, profile, controller),
    ]
    return py_trees.composites.Sequence(
        "Set Behavior 2: descend",
        memory=True,
        children=[*opening_sequence(params, profile, controller), stair_task(protocols, profile)],
    )


def aux_actuator_tree(
    front_deg: float | None,
    rear_deg: float | None,
    profile: PlatformProfile = ANDROS,
    controller: str = "predictive",
) -> Behaviour:
    """Set Auxiliary Actuators (thesis 3.2.3, fig. 3-3): front track = aux 5, rear = aux 6, each to an
    angle (degrees, flipper convention of ``ipd.core.profile``); succeeds when every given track is there."""
    _check(controller)
    children: list[Behaviour] = []
    if front_deg is not None:
        front = MoveFlipper("Aux 5: front track", "front", float(front_deg), profile, controller)
        children.append(_timed(front, FLIPPER_TIMEOUT_S))
    if rear_deg is not None:
        rear = MoveFlipper("Aux 6: rear track", "rear", float(rear_deg), profile, controller)
        children.append(_timed(rear, FLIPPER_TIMEOUT_S))
    return py_trees.composites.Parallel(
        "Set Auxiliary Actuators", ParallelPolicy.SuccessOnAll(synchronise=True), children
    )


def tree_for(
    direction: str, params: StairParams, profile: PlatformProfile = ANDROS, controller: str = "predictive"
) -> Behaviour:
    """``ascend_tree`` or ``descend_tree`` by name."""
    if direction == "ascend":
        return ascend_tree(params, profile, controller)
    if direction == "descend":
        return descend_tree(params, profile, controller)
    raise ValueError(f"direction must be 'ascend' or 'descend', not {direction!r}")
