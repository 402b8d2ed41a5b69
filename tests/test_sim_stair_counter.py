"""The simulated IR trace of a climb through the sensor pipeline of issue 3 (``ipd.core.perception``).

The flight part is exact: every nosing the beams pass is counted, a slide back of two steps takes
two off. The whole-run figure also takes in the apex, where the chassis rocks down onto the
landing on its front flippers. The scripted descent harness is a known miss: see the strict
xfail below and docs/simulator.md ("Known interactions with the stair counter").
"""

from __future__ import annotations

import pytest

from ipd.core.perception import Perception
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import LinearSlip, SimulatedRobot
from ipd.hardware.sim.scripted import ScriptedClimber, run

TWELVE = StairParams(7.0, 11.0, 12, heading_deg=90.0)
SETTLE_TICKS = 10  # the counter's detection delay is ~5 ticks (thesis 4.1.2); give it 0.5 s


def counted(direction: str, seed: int, disturbances=()):
    """(ticks, step_count after each tick) for a scripted run through Perception."""
    robot = SimulatedRobot(TWELVE, direction, seed=seed, disturbances=disturbances)
    climber = ScriptedClimber(robot, catch_at=TWELVE.steps)
    ticks = run(robot, climber, 150.0, until=lambda tr: climber.phase == "done")
    perception = Perception(robot.profile)
    perception.reset(direction)
    counts = [perception.update(tk.frame).step_count for tk in ticks]
    return ticks, counts


def count_when_beams_passed(ticks, counts, n: int) -> int:
    """The count SETTLE_TICKS after the front beam's foot first passed nosing ``n`` (ground truth)."""
    i = next(i for i, tk in enumerate(ticks) if tk.truth.ir_nosings_passed >= n)
    return counts[min(i + SETTLE_TICKS, len(counts) - 1)]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_twelve_step_climb_counts_twelve_over_the_flight(seed: int):
    ticks, counts = counted("ascend", seed)
    assert ticks[-1].truth.left_stairs
    assert count_when_beams_passed(ticks, counts, 12) == 12
    assert max(counts) == 12


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_slip_back_two_steps_takes_two_off(seed: int):
    ticks, counts = counted("ascend", seed, [LinearSlip(2, at_step=8)])
    i_slip = next(i for i, tk in enumerate(ticks) if tk.truth.nosings_passed >= 8)
    before = counts[i_slip]
    low = min(counts[i_slip:])
    truth_low = min(tk.truth.ir_nosings_passed for tk in ticks[i_slip:])
    assert low == truth_low == before - 2
    assert count_when_beams_passed(ticks, counts, 12) == 12


def test_twelve_step_climb_final_count_after_the_apex():
    results = [counted("ascend", seed)[1][-1] for seed in range(4)]
    assert results == [12, 12, 12, 12]


@pytest.mark.xfail(
    strict=True,
    reason="scripted descent (not the IPD's tree): the harness keeps the chassis level over nosing N-1, "
    "so the beams see a drop-off rather than a V and the count ends 1-3 short",
)
def test_twelve_step_descent_counts_twelve():
    results = [counted("descend", seed)[1][-1] for seed in range(4)]
    assert results == [12, 12, 12, 12]
