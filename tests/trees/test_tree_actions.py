"""Each action alone on a scripted blackboard: success, failure, running, terminate mid-way."""

from __future__ import annotations

import pytest
from py_trees.common import Status

from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.trees.actions import AlignPlatform, ComputeStairGeometry, Drive, MoveFlipper, StopRobot
from ipd.trees.decorators import Timeout


def test_compute_stair_geometry_writes_l_beta_and_protocol(board):
    node = board.bind(ComputeStairGeometry("geo", StairParams(7.0, 11.0, 12, 370.0)))
    assert board.tick(node) is Status.SUCCESS
    assert board.get("stair/length_in") == pytest.approx(12 * 13.0384, abs=1e-3)
    assert board.get("stair/pitch_deg") == pytest.approx(32.47, abs=0.01)
    assert board.get("stair/critical_length_in") == pytest.approx(1.5 * ANDROS.chassis_length_in)
    assert board.get("stair/protocol") == 2
    assert board.get("stair/heading_deg") == pytest.approx(10.0)


@pytest.mark.parametrize("params", [StairParams(7.0, 11.0, 0), StairParams(0.0, 11.0, 3)])
def test_compute_stair_geometry_fails_on_no_flight(board, params):
    node = board.bind(ComputeStairGeometry("geo", params))
    assert board.tick(node) is Status.FAILURE


@pytest.mark.parametrize("controller", ["thesis", "predictive"])
def test_align_platform_turns_the_short_way_and_succeeds_in_tolerance(board, controller):
    board.set("stair/heading_deg", 10.0)
    node = board.bind(AlignPlatform("align", controller=controller))
    assert board.tick(node, t=0.0, heading_deg=300.0) is Status.RUNNING
    assert board.get("cmd/turn_pct") == 75.0  # 70 deg clockwise through north
    board.set("stair/heading_deg", 300.0)
    node.stop(Status.INVALID)
    assert board.tick(node, t=1.0, heading_deg=10.0) is Status.RUNNING
    assert board.get("cmd/turn_pct") == -75.0  # counter-clockwise
    node.stop(Status.INVALID)
    assert board.tick(node, t=2.0, heading_deg=302.0) is Status.SUCCESS
    assert board.get("cmd/turn_pct") == 0.0


def test_align_platform_waits_for_a_first_heading_and_fails_on_a_silent_compass(board):
    node = board.bind(AlignPlatform("align"))
    assert board.tick(node, heading_deg=None) is Status.RUNNING  # median warming up
    assert board.get("cmd/turn_pct") == 0.0
    assert board.tick(node, heading_deg=30.0, stale=("compass",)) is Status.FAILURE
    assert board.get("cmd/turn_pct") == 0.0


def test_align_platform_in_a_timeout_fails_and_stops_turning(board):
    node = board.bind(Timeout(AlignPlatform("align"), 5.0))
    assert board.tick(node, t=0.0, heading_deg=90.0) is Status.RUNNING
    assert board.tick(node, t=5.0, heading_deg=90.0) is Status.RUNNING
    assert board.get("cmd/turn_pct") != 0.0
    assert board.tick(node, t=6.0, heading_deg=90.0) is Status.FAILURE
    assert board.get("cmd/turn_pct") == 0.0
    assert node.feedback_message.startswith("align: timed out after 5 s (error")


def test_align_platform_terminated_mid_way_stops_turning(board):
    node = board.bind(AlignPlatform("align"))
    assert board.tick(node, heading_deg=90.0) is Status.RUNNING
    assert board.get("cmd/turn_pct") != 0.0
    node.stop(Status.INVALID)
    assert board.get("cmd/turn_pct") == 0.0


@pytest.mark.parametrize("controller", ["thesis", "predictive"])
def test_move_flipper_raises_below_lowers_above_and_stops_around(board, controller):
    node = board.bind(MoveFlipper("front", "front", 20.0, controller=controller))
    assert board.tick(node, t=0.0, track_front_deg=0.0) is Status.RUNNING
    assert board.get("cmd/front_track_pct") > 0.0
    node.stop(Status.INVALID)
    assert board.tick(node, t=1.0, track_front_deg=40.0) is Status.RUNNING
    assert board.get("cmd/front_track_pct") < 0.0
    node.stop(Status.INVALID)
    assert board.tick(node, t=2.0, track_front_deg=20.5) is Status.SUCCESS
    assert board.get("cmd/front_track_pct") == 0.0
    assert board.get("cmd/rear_track_pct") == 0.0  # never touches the other track


def test_move_flipper_resolves_a_named_pose_from_beta(board):
    board.set("stair/pitch_deg", 30.0)
    node = board.bind(MoveFlipper("rear", "rear", "down_to_catch"))
    want = -(30.0 + ANDROS.flipper_poses.catch_extra_deg)
    assert board.tick(node, track_rear_deg=want) is Status.SUCCESS
    assert node.target_deg == pytest.approx(want)


@pytest.mark.parametrize("percepts", [dict(stale=("dwt",)), dict(track_front_deg=None, stale=("dwt",))])
def test_move_flipper_fails_without_its_sensor(board, percepts):
    node = board.bind(MoveFlipper("front", "front", 20.0))
    assert board.tick(node, **percepts) is Status.FAILURE
    assert board.get("cmd/front_track_pct") == 0.0


def test_move_flipper_waits_still_for_a_first_reading(board):
    node = board.bind(Timeout(MoveFlipper("front", "front", 20.0), 3.0))
    assert board.tick(node, t=0.0, track_front_deg=None) is Status.RUNNING
    assert board.get("cmd/front_track_pct") == 0.0
    assert board.tick(node, t=4.0, track_front_deg=None) is Status.FAILURE
    assert node.feedback_message == "front: timed out after 3 s (waiting for the front track angle)"


def test_move_flipper_fails_outside_the_mechanical_range(board):
    node = board.bind(MoveFlipper("front", "front", 120.0))
    assert board.tick(node) is Status.FAILURE


def test_move_flipper_fails_on_timeout(board):
    node = board.bind(Timeout(MoveFlipper("front", "front", 20.0), 3.0))
    assert board.tick(node, t=0.0) is Status.RUNNING
    assert board.tick(node, t=3.5) is Status.FAILURE
    assert board.get("cmd/front_track_pct") == 0.0
    assert node.decorated.status is Status.INVALID  # stopped: its terminate zeroed the rate


def test_move_flipper_terminated_mid_way_stops_the_track(board):
    node = board.bind(MoveFlipper("rear", "rear", -40.0))
    assert board.tick(node) is Status.RUNNING
    assert board.get("cmd/rear_track_pct") < 0.0
    node.stop(Status.INVALID)
    assert board.get("cmd/rear_track_pct") == 0.0


def test_drive_runs_until_its_distance(board):
    node = board.bind(Drive("drive", 50.0, distance_in=8.0))  # 4 in/s at 50 %
    assert board.tick(node, t=0.0) is Status.RUNNING
    assert board.get("cmd/drive_pct") == 50.0
    assert board.tick(node, t=1.0) is Status.RUNNING
    assert board.tick(node, t=2.1) is Status.SUCCESS
    assert board.get("cmd/drive_pct") == 0.0


def test_drive_without_distance_runs_until_stopped(board):
    node = board.bind(Drive("drive", 30.0))
    assert board.tick(node, t=0.0) is Status.RUNNING
    assert board.tick(node, t=900.0) is Status.RUNNING
    assert board.get("cmd/drive_pct") == 30.0


def test_drive_terminated_mid_way_stops(board):
    node = board.bind(Drive("drive", 30.0))
    board.tick(node)
    node.stop(Status.INVALID)
    assert board.get("cmd/drive_pct") == 0.0


def test_stop_zeroes_everything_and_waits_out_the_lag(board):
    board.set("cmd/drive_pct", 40.0)
    board.set("cmd/front_track_pct", 100.0)
    board.set("cmd/skew_turn_pct", 15.0)
    node = board.bind(StopRobot("stop"))
    assert board.tick(node, t=0.0) is Status.RUNNING
    for key in ("cmd/drive_pct", "cmd/front_track_pct", "cmd/skew_turn_pct", "cmd/turn_pct"):
        assert board.get(key) == 0.0
    assert board.tick(node, t=1.0) is Status.SUCCESS
