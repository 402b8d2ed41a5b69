"""Same seed and commands -> the same frames, bit for bit; disturbances do what they say."""

from __future__ import annotations

from ipd.core.stair_geometry import StairParams
from ipd.hardware.base import Hardware
from ipd.hardware.sim import LinearSlip, SensorDropout, SimulatedRobot, YawSlip
from ipd.hardware.sim.scripted import ScriptedClimber, run

FLIGHT = StairParams(7.0, 11.0, 6, heading_deg=270.0)


def trace(seed: int, direction: str = "ascend", disturbances=()):
    robot = SimulatedRobot(FLIGHT, direction, seed=seed, disturbances=disturbances)
    ticks = run(robot, ScriptedClimber(robot, catch_at=FLIGHT.steps), 40.0)
    return [(tk.frame, tk.command) for tk in ticks], robot


def test_same_seed_same_trace_bit_for_bit():
    for direction in ("ascend", "descend"):
        a, _ = trace(7, direction, [YawSlip(5.0, at_step=2), SensorDropout("compass", 3.0, 0.5)])
        b, _ = trace(7, direction, [YawSlip(5.0, at_step=2), SensorDropout("compass", 3.0, 0.5)])
        assert a == b
    c, _ = trace(8)
    assert c != trace(7)[0]


def test_is_a_hardware():
    assert isinstance(SimulatedRobot(FLIGHT, "ascend"), Hardware)


def test_dropout_holds_the_last_value_and_ages_it():
    robot = SimulatedRobot(FLIGHT, "ascend", disturbances=[SensorDropout("ir", 1.0, 0.5)])
    frames = [robot.read(i / 20) for i in range(40)]
    before, during, after = frames[19], frames[29], frames[31]
    assert before.ir_fresh and after.ir_fresh
    assert not during.ir_fresh
    assert during.ir_age_s == __import__("pytest").approx(during.t - before.t)
    assert during.ir_front_adc == before.ir_front_adc
    assert during.compass_fresh and during.dwt_fresh


def test_linear_slip_slides_back_down_the_flight():
    robot = SimulatedRobot(FLIGHT, "ascend", seed=1, disturbances=[LinearSlip(2, at_step=4)])
    climber = ScriptedClimber(robot, catch_at=FLIGHT.steps)
    passed = [tk.truth.nosings_passed for tk in run(robot, climber, 60.0)]
    peak = passed.index(4)
    assert min(passed[peak:]) == 2  # two nosings given back...
    assert passed[-1] == FLIGHT.steps  # ...and climbed again


def test_yaw_slip_kicks_the_heading():
    robot = SimulatedRobot(FLIGHT, "ascend", seed=2, disturbances=[YawSlip(-12.0, at_t=0.5)])
    robot.read(0.45)
    assert robot.truth.skew_deg == 0.0
    robot.read(0.5)
    assert robot.truth.skew_deg == -12.0
    assert robot.truth.heading_deg == 258.0
