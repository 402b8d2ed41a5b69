"""The stair-position estimator in the closed loop: trees + kinematic world (issue 12).

Each run ends with the exact count and SUCCESS, the world's own count of the nosings agreeing;
the surface run has texture and overhanging nosings that the rules counter loses.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from py_trees.common import Status

from ipd.core.frames import STOP
from ipd.core.perception import Perception
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.core.stair_surface import SurfaceSpec
from ipd.hardware.sim import SimulatedRobot
from ipd.service.simulate import run_behavior
from ipd.trees.builders import tree_for
from ipd.trees.runner import BehaviorRunner

ESTIMATOR = replace(ANDROS, counter="estimator")


@pytest.mark.parametrize(
    ("direction", "rise", "run", "steps"),
    [("ascend", 7, 11, 6), ("descend", 7, 11, 6), ("ascend", 7, 11, 2)],
)
def test_exact_count_and_success(direction: str, rise: int, run: int, steps: int) -> None:
    r = run_behavior(direction, StairParams(rise, run, steps, 90.0), profile=ESTIMATOR, seed=1)
    assert (r["result"], r["steps_counted"], r["steps_true"]) == ("SUCCESS", steps, steps), r
    assert r["left_stairs"], r


def _surface_run(counter: str, surface: SurfaceSpec, params: StairParams) -> tuple[bool, int, int]:
    """run_behavior's loop with a surface on the world's beams: (success, count, world's count)."""
    profile = replace(ANDROS, counter=counter)
    robot = SimulatedRobot(params, "ascend", profile=profile, seed=2, surface=surface)
    perception = Perception(profile)
    perception.reset("ascend", params)
    runner = BehaviorRunner(tree_for("ascend", params, profile, "predictive"), profile, "sim")
    k, cmd, p = 0, STOP, None
    while not runner.finished and k < (120 + 15 * params.steps) * profile.tick_hz:
        t = k / profile.tick_hz
        p = perception.update(
            robot.read(t), (cmd.linear_x_pct > 0) - (cmd.linear_x_pct < 0), cmd.linear_x_pct
        )
        cmd = runner.tick(p)
        robot.write(cmd, t)
        k += 1
    assert p is not None
    ok = runner.finished and runner.status is Status.SUCCESS
    return ok, p.step_count, robot.truth.nosings_passed


def test_textured_overhanging_flight_counted_exactly() -> None:
    params = StairParams(7, 11, 6, 90.0)
    surface = SurfaceSpec(texture_rms_in=0.05, texture_seed=2, overhang_in=1.0)
    assert _surface_run("estimator", surface, params) == (True, 6, 6)


@pytest.mark.slow
def test_a_flight_steeper_than_its_whole_inch_numbers_keeps_its_count() -> None:
    """6.46 / 11.75 in (28.8 deg) is given as 6 / 12 (26.6 deg): past the inclinometer's 20 deg rail
    the body is steeper than the nominal flight; with alternatives only up to the nominal pitch the
    count fell 9 behind over 27 steps (docs/CAMPAIGN.md, 2026-12-22 second session)."""
    params = StairParams(6.46, 11.75, 27, 310.4)
    r = run_behavior("ascend", params, profile=ESTIMATOR, seed=2404479399)
    assert (r["result"], r["steps_counted"], r["steps_true"]) == ("SUCCESS", 27, 27), r
