"""Conditions and guards alone on a scripted blackboard."""

from __future__ import annotations

import pytest
from py_trees.common import Status

from ipd.trees.conditions import (
    IsProtocol,
    LandingEdgeAhead,
    WaitForApex,
    WaitForLevel,
    WaitForNoseDown,
    WaitForNoseRising,
    WaitForSteps,
)
from ipd.trees.decorators import Timeout
from ipd.trees.guards import ClimbEvidence, SkewAlignmentGuard, StairCounterGuard


def test_is_protocol_follows_the_arbiter(board):
    one, two = board.bind(IsProtocol("p1", 1)), board.bind(IsProtocol("p2", 2))
    board.set("stair/protocol", 2)
    assert board.tick(one) is Status.FAILURE
    assert board.tick(two) is Status.SUCCESS


def test_wait_for_two_steps(board):
    node = board.bind(WaitForSteps("two", count=2))
    board.set("counter/steps", 1)
    assert board.tick(node, t=0.0) is Status.RUNNING
    board.set("counter/steps", 2)
    assert board.tick(node, t=1.0) is Status.SUCCESS


@pytest.mark.parametrize(("from_end", "wanted"), [(0, 12), (2, 10)])
def test_wait_for_last_and_third_to_last_step(board, from_end, wanted):
    node = board.bind(WaitForSteps("w", from_end=from_end))
    board.set("counter/steps", wanted - 1)
    assert board.tick(node, t=0.0) is Status.RUNNING
    assert node.wanted == wanted
    board.set("counter/steps", wanted)
    assert board.tick(node, t=0.1) is Status.SUCCESS


def test_wait_for_steps_follows_a_count_that_goes_back(board):
    node = board.bind(WaitForSteps("w", from_end=0))
    board.set("counter/steps", 11)
    assert board.tick(node, t=0.0) is Status.RUNNING
    board.set("counter/steps", 9)  # slipped back two steps
    assert board.tick(node, t=0.1) is Status.RUNNING
    board.set("counter/steps", 12)
    assert board.tick(node, t=0.2) is Status.SUCCESS


def test_waits_fail_on_timeout(board):
    node = board.bind(Timeout(WaitForSteps("w", count=2), 5.0))
    assert board.tick(node, t=0.0) is Status.RUNNING
    assert board.tick(node, t=5.0) is Status.RUNNING
    assert board.tick(node, t=5.5) is Status.FAILURE
    assert node.feedback_message == "w: timed out after 5 s (step 0 of 2)"
    node.stop(Status.INVALID)  # a new run of the wait starts its own clock
    assert board.tick(node, t=6.0) is Status.RUNNING
    board.set("counter/steps", 2)
    assert board.tick(node, t=20.0) is Status.SUCCESS  # reached on the tick it would time out: reached


def test_landing_edge_by_end_of_world_with_the_floor_fallen_away(board):
    board.set("evidence/climb", ClimbEvidence(travel_in=10.0))
    node = board.bind(Timeout(LandingEdgeAhead("edge"), 30.0))
    assert board.tick(node, t=0.0, end_of_world=False) is Status.RUNNING
    assert board.tick(node, t=0.5, end_of_world=True, ir_front_in=7.0) is Status.RUNNING  # not yet
    assert board.tick(node, t=1.0, end_of_world=True, ir_front_in=11.0) is Status.SUCCESS
    node.stop(Status.INVALID)
    assert board.tick(node, t=2.0) is Status.RUNNING
    assert board.tick(node, t=40.0) is Status.FAILURE  # the Timeout


def test_landing_edge_fails_where_the_ground_rises_or_after_its_bound(board):
    board.set("evidence/climb", ClimbEvidence(travel_in=10.0))
    node = board.bind(LandingEdgeAhead("edge"))
    # a nose lifted out of the level band is not the edge, and fails once it has held TILT_HOLD_S
    assert board.tick(node, t=0.0, pitch_deg=5.0, end_of_world=True, ir_front_in=11.0) is Status.RUNNING
    assert board.tick(node, t=0.6, pitch_deg=5.0, end_of_world=True, ir_front_in=11.0) is Status.FAILURE
    assert "the ground rises ahead" in node.feedback_message
    board.set("evidence/climb", ClimbEvidence(travel_in=67.0))
    node.stop(Status.INVALID)
    assert board.tick(node) is Status.FAILURE
    assert node.feedback_message == "wrong place: no landing edge within 66 in"


def test_landing_edge_ignores_the_tilt_of_a_start(board):
    """The inclinometer reads the specific force: a start's acceleration tilts it for a moment."""
    board.set("evidence/climb", ClimbEvidence(travel_in=1.0))
    node = board.bind(LandingEdgeAhead("edge"))
    assert board.tick(node, t=0.0, pitch_deg=0.0) is Status.RUNNING
    assert board.tick(node, t=0.05, pitch_deg=4.6) is Status.RUNNING
    assert board.tick(node, t=0.3, pitch_deg=4.6) is Status.RUNNING
    assert board.tick(node, t=0.35, pitch_deg=0.5) is Status.RUNNING
    assert board.tick(node, t=0.8, pitch_deg=4.6) is Status.RUNNING  # the hold restarted


def test_wait_for_level_needs_the_pitch_held(board):
    node = board.bind(WaitForLevel("level", hold_s=0.5))
    assert board.tick(node, t=0.0, pitch_deg=30.0) is Status.RUNNING
    assert board.tick(node, t=0.1, pitch_deg=2.0) is Status.RUNNING
    assert board.tick(node, t=0.3, pitch_deg=9.0) is Status.RUNNING  # not yet settled: restarts
    assert board.tick(node, t=0.4, pitch_deg=1.0) is Status.RUNNING
    assert board.tick(node, t=0.95, pitch_deg=-1.0) is Status.SUCCESS


def test_wait_for_on_flight_is_nose_down_by_most_of_beta(board):
    board.set("stair/pitch_deg", 30.0)
    node = board.bind(WaitForNoseDown("on"))
    assert board.tick(node, pitch_deg=-10.0) is Status.RUNNING
    assert board.tick(node, pitch_deg=-25.0) is Status.SUCCESS


def test_over_the_apex_is_half_the_peak_pitch_so_a_short_flight_triggers_it_too(board):
    board.set("stair/pitch_deg", 33.0)  # beta; a 2-step flight only pitches the body to ~17
    node = board.bind(WaitForApex("apex", fraction=0.5))
    assert board.tick(node, t=0.0, pitch_deg=14.0) is Status.RUNNING  # still climbing
    assert board.tick(node, t=0.1, pitch_deg=17.0) is Status.RUNNING  # the peak
    assert board.tick(node, t=0.2, pitch_deg=10.0) is Status.RUNNING  # tipping, not yet half
    assert board.tick(node, t=0.3, pitch_deg=8.0) is Status.SUCCESS
    node.stop(Status.INVALID)  # a new wait forgets the old peak; level ground is no climb
    assert board.tick(node, t=1.0, pitch_deg=2.0) is Status.RUNNING
    assert board.tick(node, t=1.1, pitch_deg=0.0) is Status.RUNNING


def test_nose_rising_needs_the_stair_line_first_then_a_rise_off_its_lowest_pitch(board):
    board.set("stair/pitch_deg", 30.0)
    node = board.bind(WaitForNoseRising("floor", fraction=0.85, rise_deg=2.0))
    assert board.tick(node, t=0.0, pitch_deg=-14.0) is Status.RUNNING  # tipping onto the flight
    assert board.tick(node, t=0.1, pitch_deg=-10.0) is Status.RUNNING  # a rise, but not on the line
    assert board.tick(node, t=0.2, pitch_deg=-30.2) is Status.RUNNING  # on the stair line
    assert board.tick(node, t=0.3, pitch_deg=-29.5) is Status.RUNNING  # noise-sized
    assert board.tick(node, t=0.4, pitch_deg=-28.0) is Status.SUCCESS  # 2.2 deg off the lowest
    node.stop(Status.INVALID)  # a new wait forgets the trough
    assert board.tick(node, t=1.0, pitch_deg=-28.0) is Status.RUNNING


def test_wait_for_pitch_fails_without_the_compass(board):
    node = board.bind(WaitForLevel("level"))
    assert board.tick(node, pitch_deg=None) is Status.RUNNING
    assert board.tick(node, pitch_deg=None, stale=("compass",)) is Status.FAILURE


def test_skew_guard_holds_inside_tolerance_and_turns_against_a_slip(board):
    board.set("stair/heading_deg", 90.0)
    node = board.bind(SkewAlignmentGuard("skew"))
    assert board.tick(node, heading_deg=93.0) is Status.RUNNING
    assert board.get("cmd/skew_turn_pct") == 0.0
    assert board.tick(node, heading_deg=98.0) is Status.RUNNING  # slipped clockwise by 8
    assert board.get("cmd/skew_turn_pct") == -15.0
    assert board.tick(node, heading_deg=75.0) is Status.RUNNING  # counter-clockwise by 15
    assert board.get("cmd/skew_turn_pct") == 25.0
    assert node.max_skew_deg == pytest.approx(15.0)


def test_skew_guard_never_touches_the_linear_command(board):
    board.set("cmd/drive_pct", 40.0)
    node = board.bind(SkewAlignmentGuard("skew"))
    for h in (0.0, 8.0, 20.0, 340.0):
        board.tick(node, heading_deg=h)
        assert board.get("cmd/drive_pct") == 40.0
        assert board.get("cmd/stop") is False


def test_skew_guard_stops_and_fails_beyond_25(board):
    node = board.bind(SkewAlignmentGuard("skew"))
    assert board.tick(node, heading_deg=330.0) is Status.FAILURE  # -30 deg
    assert board.get("cmd/stop") is True
    assert board.get("cmd/skew_turn_pct") == 0.0


def test_skew_guard_fails_safe_when_the_compass_is_silent(board):
    node = board.bind(SkewAlignmentGuard("skew"))
    assert board.tick(node, stale=("compass",)) is Status.FAILURE
    assert board.get("cmd/stop") is True


def test_skew_guard_terminated_mid_correction_stops_turning(board):
    node = board.bind(SkewAlignmentGuard("skew"))
    board.tick(node, heading_deg=12.0)
    assert board.get("cmd/skew_turn_pct") != 0.0
    node.stop(Status.INVALID)
    assert board.get("cmd/skew_turn_pct") == 0.0


def test_stair_counter_guard_publishes_the_signed_count(board):
    node = board.bind(StairCounterGuard("counter"))
    assert board.tick(node, step_count=3) is Status.RUNNING
    assert board.get("counter/steps") == 3
    assert board.tick(node, step_count=1) is Status.RUNNING
    assert board.get("counter/steps") == 1


def test_stair_counter_guard_fails_safe_when_the_ir_is_silent(board):
    node = board.bind(StairCounterGuard("counter"))
    assert board.tick(node, stale=("ir",)) is Status.FAILURE
    assert board.get("cmd/stop") is True
