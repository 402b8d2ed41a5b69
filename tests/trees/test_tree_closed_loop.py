"""Whole behaviours in the simulated stair world: the tree sees only Percepts, the asserts read the
ground truth."""

from __future__ import annotations

import pytest
from ipd.hardware.sim import LinearSlip, YawSlip

from ipd.simulate import run_behavior
from ipd.stair_geometry import StairParams

pytestmark = pytest.mark.slow


def assert_clean_finish(r: dict, steps: int) -> None:
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_true"] == steps
    assert r["steps_counted"] == steps
    assert r["hazards"] == []
    assert r["left_stairs"]


@pytest.mark.parametrize("steps", [2, 3])
def test_ascend_protocol_1_short_flight(steps):
    counts = []
    r = run_behavior(
        "ascend",
        StairParams(7.0, 11.0, steps, 0.0),
        seed=1,
        observer=lambda k: counts.append(k.percepts.step_count),
    )
    assert r["protocol"] == 1
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_true"] == steps and r["hazards"] == [] and r["left_stairs"]
    # The count the tree acted on is right. Known (sensor pipeline, reported): on a short flight the
    # body's pitch-over at the apex sweeps the beams back over the last nosing and the counter may
    # take one step off after the protocol no longer uses the count; so the final count is not asserted.
    assert max(counts) == steps


def test_ascend_protocol_2_twelve_steps():
    r = run_behavior("ascend", StairParams(7.0, 11.0, 12, 45.0), seed=2, start_heading_deg=10.0)
    assert r["protocol"] == 2
    assert_clean_finish(r, 12)
    assert abs(r["final_heading_error_deg"]) < 6.0


def test_descend_protocol_2_twelve_steps():
    r = run_behavior("descend", StairParams(7.0, 11.0, 12, 180.0), seed=3)
    assert r["protocol"] == 2
    assert_clean_finish(r, 12)


def test_a_yaw_slip_is_corrected_by_the_skew_guard():
    counts = []
    r = run_behavior(
        "ascend",
        StairParams(7.0, 11.0, 12, 0.0),
        seed=4,
        disturbances=[YawSlip(15.0, at_step=5)],
        observer=lambda k: counts.append(k.percepts.step_count),
    )
    assert r["max_skew_deg"] >= 14.0
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_true"] == 12 and r["hazards"] == [] and r["left_stairs"]
    assert max(counts) == 12  # the count the tree acted on (see the short-flight test for the apex)
    assert abs(r["final_heading_error_deg"]) < 6.0


def test_a_skew_beyond_25_stops_the_robot_and_fails():
    r = run_behavior(
        "ascend", StairParams(7.0, 11.0, 12, 0.0), seed=5, disturbances=[YawSlip(35.0, at_step=4)]
    )
    assert r["result"] == "FAILURE"
    assert "skew" in r["reason"]
    assert r["steps_true"] < 12  # stopped on the flight


def test_a_slip_back_of_two_steps_is_followed_by_the_count():
    seen = []
    r = run_behavior(
        "ascend",
        StairParams(7.0, 11.0, 12, 0.0),
        seed=4,
        disturbances=[LinearSlip(2, at_step=6)],
        observer=lambda k: seen.append((k.percepts.step_count, k.robot.truth.ir_nosings_passed)),
    )
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_true"] == 12 and r["hazards"] == [] and r["left_stairs"]
    counts = [c for c, _ in seen]
    fall = max(max(counts[: i + 1]) - c for i, c in enumerate(counts))
    assert fall == 2  # the count went back with the slip ...
    assert 12 in counts  # ... and on up to the last step, which ended the climb
