"""Whole behaviours in the simulated stair world: the tree sees only Percepts, the asserts read the
ground truth."""

from __future__ import annotations

import pytest

from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import LinearSlip, YawSlip
from ipd.service.simulate import run_behavior

pytestmark = pytest.mark.slow


def assert_clean_finish(r: dict, steps: int) -> None:
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_true"] == steps
    assert r["steps_counted"] == steps
    assert r["hazards"] == []
    assert r["left_stairs"]


@pytest.mark.parametrize(
    ("rise", "run", "steps"), [(7.0, 11.0, 2), (7.0, 11.0, 3), (8.5, 9.0, 3), (6.0, 12.0, 4)]
)
def test_ascend_protocol_1_short_flight(rise, run, steps):
    r = run_behavior("ascend", StairParams(rise, run, steps, 0.0), seed=1)
    assert r["protocol"] == 1
    assert_clean_finish(r, steps)


@pytest.mark.parametrize(
    ("rise", "run", "steps"),
    [
        (7.0, 11.0, 2),  # the level-beam drop-off: rule 5 of docs/stair_counter.md
        (7.0, 10.5, 3),
        (8.5, 12.0, 3),
        (7.0, 11.0, 4),
        (6.0, 12.0, 4),
    ],
)
def test_descend_protocol_1_short_flight(rise, run, steps):
    r = run_behavior("descend", StairParams(rise, run, steps, 90.0), seed=2)
    assert r["protocol"] == 1
    assert_clean_finish(r, steps)


@pytest.mark.parametrize("steps", [2, 3, 4])
def test_descend_protocol_1_never_drops_the_nose_nor_stalls(steps):
    """Whatever the counter makes of it, the short descent ends on the floor, whole, with no hazard."""
    r = run_behavior("descend", StairParams(8.5, 9.0, steps, 0.0), seed=3, start_heading_deg=40.0)
    assert r["result"] == "SUCCESS", r["reason"]
    assert r["steps_true"] == steps and r["hazards"] == [] and r["left_stairs"]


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
    r = run_behavior(
        "ascend", StairParams(7.0, 11.0, 12, 0.0), seed=4, disturbances=[YawSlip(15.0, at_step=5)]
    )
    assert r["max_skew_deg"] >= 14.0
    assert_clean_finish(r, 12)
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
        observer=lambda k: seen.append((k.percepts.step_count, k.truth.ir_nosings_passed)),
    )
    assert_clean_finish(r, 12)
    counts = [c for c, _ in seen]
    fall = max(max(counts[: i + 1]) - c for i, c in enumerate(counts))
    assert fall == 2  # the count went back with the slip, and on up to the exact final count
