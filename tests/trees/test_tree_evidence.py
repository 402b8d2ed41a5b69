"""Issue 12, the tree side: success only when the evidence agrees, the wrong place fails early,
timeouts grow with the flight, and the pitch triggers hold with the TCM2's saturated inclinometer."""

from __future__ import annotations

import math

import pytest
from py_trees.common import Status

from ipd.core.frames import STOP
from ipd.core.perception import Perception
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.simulate import run_behavior
from ipd.trees.builders import ASCEND_PCT, CATCH_PCT, EDGE_PCT, flight_wait_s, tree_for
from ipd.trees.conditions import (
    APPROACH_MAX_IN,
    TRAVEL_TOLERANCE_STEPS,
    EvidenceAgrees,
    WaitForApex,
    WaitForNoseDown,
    pitch_cap_deg,
)
from ipd.trees.guards import ClimbEvidence
from ipd.trees.runner import BehaviorRunner

FLIGHT = StairParams(7.0, 11.0, 12, 0.0)


def run_placed(tree: str, world: str, params: StairParams, start_offset_in: float, seed: int = 1) -> dict:
    """A behaviour where the world puts the robot (``world``: "ascend" = at the foot facing up,
    "descend" = on the landing facing down), not where the behaviour expects it: the tick of
    ``ipd.service.simulate.run_behavior`` with the two chosen apart."""
    robot = SimulatedRobot(params, world, profile=ANDROS, seed=seed, start_offset_in=start_offset_in)
    perception = Perception(ANDROS)
    perception.reset(tree)
    runner = BehaviorRunner(tree_for(tree, params, ANDROS), ANDROS, f"placed-{tree}-{world}")
    cmd, t, k = STOP, 0.0, 0
    while not runner.finished and k < 20 * 600:
        frame = robot.read(t)
        p = perception.update(frame, drive_sign=(cmd.linear_x_pct > 0) - (cmd.linear_x_pct < 0))
        cmd = runner.tick(p)
        robot.write(cmd, t)
        k += 1
        t = k / ANDROS.tick_hz
    for _ in range(20):  # the lag runs out
        robot.read(t)
        robot.write(STOP, t)
        k += 1
        t = k / ANDROS.tick_hz
    failed = [r for r in runner.snapshot() if r["status"] == "FAILURE" and r["feedback"]]
    return {
        "status": runner.status,
        "reason": failed[-1]["feedback"] if failed else "",
        "last_command": runner.last_command,
        "truth": robot.truth,
        "landing_edge_x_in": robot.stair.landing_x_in,
    }


# -- the wrong place fails early, with the reason, before the robot is on a flight -----------------
@pytest.mark.slow
def test_ascend_at_the_top_of_a_flight_fails_before_the_edge():
    r = run_placed("ascend", "descend", FLIGHT, start_offset_in=24.0)
    assert r["status"] is Status.FAILURE and r["last_command"].is_stop
    assert "the ground falls away ahead" in r["reason"]
    truth = r["truth"]
    assert truth.hazards == () and abs(truth.pitch_deg) < 2.0  # level: the body has not tipped
    # the front beam, 6 in behind the front axle, saw the edge: the axle is a few inches past it,
    # the centre of the body well back on the landing
    assert truth.x_in - r["landing_edge_x_in"] > 10.0


@pytest.mark.slow
def test_descend_at_the_foot_of_a_flight_fails_as_the_ground_rises():
    r = run_placed("descend", "ascend", FLIGHT, start_offset_in=24.0)
    assert r["status"] is Status.FAILURE and r["last_command"].is_stop
    assert "the ground rises ahead" in r["reason"]
    assert r["truth"].nosings_passed == 0  # the front axle never reached riser 1
    assert r["truth"].distance_travelled_in < 24.0 + 6.0


@pytest.mark.slow
def test_ascend_with_no_flight_ahead_fails_within_the_approach_bound():
    bound = APPROACH_MAX_IN + ANDROS.flipper_length_in
    r = run_placed("ascend", "ascend", FLIGHT, start_offset_in=200.0)
    assert r["status"] is Status.FAILURE
    assert r["reason"] == f"wrong place: no flight rises ahead within {bound:.0f} in"
    assert r["truth"].nosings_passed == 0
    # dead reckoning stops at the bound; the lag (lead_s at 40 %) adds about an inch
    assert bound < r["truth"].distance_travelled_in < bound + 3.0


@pytest.mark.slow
def test_descend_with_no_landing_edge_fails_within_the_approach_bound():
    bound = APPROACH_MAX_IN + ANDROS.chassis_length_in / 2 - ANDROS.ir_front_x_in
    r = run_placed("descend", "descend", FLIGHT, start_offset_in=200.0)
    assert r["status"] is Status.FAILURE
    assert r["reason"] == f"wrong place: no landing edge within {bound:.0f} in"
    assert r["truth"].nosings_passed == 0 and r["truth"].hazards == ()
    assert bound < r["truth"].distance_travelled_in < bound + 3.0


# -- success only when the evidence agrees ----------------------------------------------------------
def _evidence(**kw) -> ClimbEvidence:
    step = FLIGHT.step_length_in
    base = dict(
        travel_in=400.0, max_pitch_deg=20.0, min_pitch_deg=-0.5, pitch_deg=0.0, steps=12, max_steps=12
    )
    base.update(travel_at_first_step=30.0, travel_at_max_steps=30.0 + 11 * step)
    base.update(kw)
    return ClimbEvidence(**base)


def _check(board, evidence: ClimbEvidence, counted: int = 12, pitch: float = 0.5, direction: int = 1):
    board.set("stair/pitch_deg", FLIGHT.pitch_deg)
    board.set("counter/steps", counted)
    board.set("evidence/climb", evidence)
    node = board.bind(EvidenceAgrees("check", direction, FLIGHT))
    # ticked at 20 Hz after the stop until it decides: the level must hold (TILT_HOLD_S)
    status, k = board.tick(node, t=0.0, pitch_deg=pitch), 0
    while status is Status.RUNNING and k < 20 * 10:
        k += 1
        status = board.tick(node, t=k / 20.0, pitch_deg=pitch)
    return status, node


def test_evidence_agrees_on_a_clean_ascent(board):
    status, node = _check(board, _evidence())
    assert status is Status.SUCCESS, node.feedback_message
    assert board.get("cmd/stop") is False


@pytest.mark.parametrize(
    ("kw", "counted", "pitch", "why"),
    [
        ({}, 11, 0.5, "count 11 is not the flight's 12 steps"),
        ({"max_pitch_deg": 6.0}, 12, 0.5, "the pitch never reached the flight's"),
        ({}, 12, 9.0, "the body is not level at the end"),
        ({"travel_at_max_steps": 30.0 + 9 * FLIGHT.step_length_in}, 12, 0.5, "travel 117 in from step 1"),
        # climbing, the belts' slip (CLIMB_SLIP_MAX) widens the upper bound: 11 steps' travel x 2
        ({"travel_at_max_steps": 30.0 + 26 * FLIGHT.step_length_in}, 12, 0.5, "travel 339 in from step 1"),
    ],
)
def test_evidence_disagrees_names_the_reason_and_stops(board, kw, counted, pitch, why):
    status, node = _check(board, _evidence(**kw), counted, pitch)
    assert status is Status.FAILURE
    assert node.feedback_message.startswith("evidence disagrees: " + why)
    assert board.get("cmd/stop") is True


def test_the_level_is_read_once_the_stop_has_settled(board):
    """The inclinometer reads the specific force: the stop's deceleration tilts it for a moment."""
    board.set("stair/pitch_deg", FLIGHT.pitch_deg)
    board.set("counter/steps", 12)
    board.set("evidence/climb", _evidence())
    node = board.bind(EvidenceAgrees("check", 1, FLIGHT))
    assert board.tick(node, t=0.0, pitch_deg=-6.9) is Status.RUNNING  # decelerating
    assert board.tick(node, t=0.3, pitch_deg=0.2) is Status.RUNNING  # level, not yet held
    assert board.tick(node, t=0.85, pitch_deg=0.1) is Status.SUCCESS
    assert node.settle_s() < 2.0


def test_climbing_travel_allows_the_belts_slip(board):
    # 20 % more travel than the climb (the belts slipping on the nosings) still agrees ...
    slipped = 30.0 + 1.2 * 11 * FLIGHT.step_length_in
    assert _check(board, _evidence(travel_at_max_steps=slipped))[0] is Status.SUCCESS
    # ... but not descending, where a slip makes way without travel
    down = dict(max_pitch_deg=0.5, min_pitch_deg=-20.0)
    assert _check(board, _evidence(travel_at_max_steps=slipped, **down), direction=-1)[0] is Status.FAILURE


def test_a_slide_back_only_keeps_the_travel_bound_gravity_allows(board):
    # climbing, a slide adds travel the robot never made good: long is fine after a slide back ...
    long = 30.0 + 14 * FLIGHT.step_length_in
    assert _check(board, _evidence(travel_at_max_steps=long, steps_taken_off=2))[0] is Status.SUCCESS
    # ... short never is (no slide climbs for the robot)
    short = 30.0 + 9 * FLIGHT.step_length_in
    assert _check(board, _evidence(travel_at_max_steps=short, steps_taken_off=2))[0] is Status.FAILURE
    # descending it is the other way round: a slide makes way without travel
    down = dict(max_pitch_deg=0.5, min_pitch_deg=-20.0)
    assert _check(board, _evidence(travel_at_max_steps=short, **down), direction=-1)[0] is Status.SUCCESS
    assert _check(board, _evidence(travel_at_max_steps=long, **down), direction=-1)[0] is Status.FAILURE


def test_travel_tolerance_tells_one_step_from_none():
    assert 0.0 < TRAVEL_TOLERANCE_STEPS < 1.0


def test_the_travel_allows_for_whole_inch_rise_and_run(board):
    """A flight of 8.1 x 9.51 in, 18 steps, is given as 8 x 10 in: its true travel from step 1 to 18
    (17 true steps, 212 in) is 6 in short of 17 steps of 12.8 in, and is no miscount; two steps off
    still are, as on a 12-step flight one step off (below) is not. (Climbing, more travel is the
    belts' slip, ``CLIMB_SLIP_MAX``: only the short side refuses; descending, the long side.)"""
    given, true_step = StairParams(8.0, 10.0, 18, 0.0), math.hypot(8.1, 9.51)
    board.set("stair/pitch_deg", given.pitch_deg)
    board.set("stair/steps", 18)
    board.set("counter/steps", 18)
    down = dict(max_pitch_deg=0.5, min_pitch_deg=-20.0)
    cases = ((17, 1, True), (15, 1, False), (17, -1, True), (19, -1, False))
    for steps_travelled, direction, ok in cases:
        ev = _evidence(
            steps=18,
            max_steps=18,
            travel_at_first_step=30.0,
            travel_at_max_steps=30.0 + steps_travelled * true_step,
            **({} if direction > 0 else down),
        )
        board.set("evidence/climb", ev)
        node = board.bind(EvidenceAgrees("check", direction, given))
        status, k = board.tick(node, t=0.0, pitch_deg=0.5), 0
        while status is Status.RUNNING and k < 40:  # the level must hold (TILT_HOLD_S)
            k += 1
            status = board.tick(node, t=k / 20.0, pitch_deg=0.5)
        assert (status is Status.SUCCESS) is ok, node.feedback_message


# -- the inclinometer saturates: pitch triggers still fire --------------------------------------------
def test_pitch_triggers_are_capped_to_the_inclinometer_range(board):
    assert ANDROS.inclinometer_range_deg == 20.0
    assert pitch_cap_deg(ANDROS, 0.7 * 32.5) == pytest.approx(19.0)
    board.set("stair/pitch_deg", 32.5)  # on the flight the body is at -32.5; the TCM2 reads -20
    node = board.bind(WaitForNoseDown("on"))
    assert board.tick(node, pitch_deg=-15.0) is Status.RUNNING
    assert board.tick(node, pitch_deg=-20.0) is Status.SUCCESS


def test_over_the_apex_from_a_saturated_peak(board):
    node = board.bind(WaitForApex("apex", fraction=0.5))
    assert board.tick(node, t=0.0, pitch_deg=20.0) is Status.RUNNING  # at the limit: truly steeper
    assert board.tick(node, t=0.1, pitch_deg=18.0) is Status.RUNNING  # on the nosings, noise
    assert board.tick(node, t=0.2, pitch_deg=14.9) is Status.SUCCESS  # tipped onto the landing


# -- timeouts grow with the flight --------------------------------------------------------------------
def test_flight_waits_grow_with_the_flight_and_fit_a_healthy_climb():
    waits = [flight_wait_s(StairParams(7.0, 11.0, n), ASCEND_PCT) for n in (2, 20, 60, 200)]
    assert waits == sorted(waits) and waits[0] > 100.0
    long = StairParams(7.0, 11.0, 200)
    # twice the time to drive the whole flight at the stage's speed, however long
    climb_s = long.length_in / (ASCEND_PCT / 100 * ANDROS.max_speed_in_s)
    assert flight_wait_s(long, ASCEND_PCT) > 2 * climb_s
    assert flight_wait_s(long, EDGE_PCT) > flight_wait_s(long, ASCEND_PCT)
    assert math.isfinite(flight_wait_s(StairParams(7.0, 11.0, 2), CATCH_PCT))


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["ascend", "descend"])
@pytest.mark.parametrize("steps", [2, 20, 60, 200])  # 200: the most Set Behavior accepts
def test_flights_of_every_length_climb_with_the_evidence(direction, steps):
    r = run_behavior(direction, StairParams(7.0, 11.0, steps, 0.0), seed=steps)
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_counted"] == r["steps_true"] == steps and r["hazards"] == [] and r["left_stairs"]


@pytest.mark.slow
def test_front_tracks_go_in_line_only_once_the_body_lies_on_the_stair_line():
    """Ascend protocol 2, stage 3: with the count alone (two steps) the body was still pitching up
    and the lagging flipper met the next riser; now the stage starts with the body on the line."""
    params = StairParams(7.0, 11.0, 12, 0.0)
    at_stage_3 = []

    def watch(k):
        if k.stage == 3 and not at_stage_3:
            at_stage_3.append(k.truth)

    r = run_behavior("ascend", params, seed=5, observer=watch)
    assert r["result"] == "SUCCESS", r["reason"]
    truth = at_stage_3[0]
    assert truth.pitch_deg > 0.85 * params.pitch_deg  # truly on the line: the TCM2 read only 20
    assert truth.rear_axle_x_in > 0.0  # the rear axle is past riser 1


@pytest.mark.parametrize("counter", ["rules", "estimator"])
def test_the_travel_evidence_is_the_drive_under_either_counter(board, counter):
    """The travel that ``EvidenceAgrees`` checks the count against is dead-reckoned from the drive,
    never the estimator's own flight distance (its count is its position: they always agree)."""
    from ipd.core.halting import lead_s
    from ipd.trees.guards import EvidenceGuard

    node = board.bind(EvidenceGuard("evidence", ANDROS))
    board.set("cmd/drive_pct", 50.0)
    extra = {} if counter == "rules" else {"flight_phase": "on_flight", "step_confidence": 0.9}
    dt, ticks = ANDROS.tick_s, 100
    for k in range(ticks):
        # the estimator's distance runs at 10x the drive: if it were read, the travel would show it
        far = 10 * k * dt * 0.5 * ANDROS.max_speed_in_s if counter == "estimator" else None
        board.tick(node, t=k * dt, counter=counter, flight_distance_in=far, **extra)
    lag = max(1, round(lead_s(ANDROS) / dt))  # the drive acts this many ticks after it is written
    expected = (ticks - lag) * dt * 0.5 * ANDROS.max_speed_in_s
    assert board.get("evidence/climb").travel_in == pytest.approx(expected, abs=1e-6)
