"""The Andros link's 5 Hz sampling and 0.2 s lag, and each hazard rule of docs/simulator.md."""

from __future__ import annotations

import math

from ipd.core.frames import STOP, ActuatorCommand
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimNoise, SimulatedRobot, YawSlip
from ipd.hardware.sim.scripted import ScriptedClimber, run, servo_pct

FLIGHT = StairParams(7.0, 11.0, 12)
HZ = ANDROS.tick_hz


def drive(robot: SimulatedRobot, schedule, duration_s: float):
    """Tick at 20 Hz writing ``schedule(t, frame)``; returns the truth after each tick."""
    out = []
    for i in range(round(duration_s * HZ) + 1):
        t = i / HZ
        frame = robot.read(t)
        robot.write(schedule(t, frame), t)
        out.append(robot.truth)
    return out


def kinds(robot: SimulatedRobot) -> list[str]:
    return [h.kind for h in robot.truth.hazards]


def test_a_stop_on_a_link_instant_acts_lag_late():
    robot = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=200.0)
    truths = drive(robot, lambda t, f: ActuatorCommand(100.0) if t < 1.0 else STOP, 2.0)
    x = {round(tr.t, 2): tr.x_in for tr in truths}
    speed = ANDROS.max_speed_in_s
    assert x[1.0] < x[1.1] < x[1.2]  # still moving after the stop was written at 1.0
    assert x[1.2] == x[1.25] == x[2.0]  # stopped exactly lag = 0.2 s later
    assert x[1.2] - x[1.0] == __import__("pytest").approx(speed * ANDROS.actuation_lag_s)
    # It started lag late too: the first sample at t = 0 acts at 0.2.
    assert x[0.0] == x[0.2] < x[0.25]


def test_a_stop_between_link_instants_waits_for_the_next_sample():
    robot = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=200.0)
    truths = drive(robot, lambda t, f: ActuatorCommand(100.0) if t < 1.05 else STOP, 2.0)
    x = {round(tr.t, 2): tr.x_in for tr in truths}
    assert x[1.35] < x[1.4] == x[2.0]  # sampled at 1.2, acting at 1.4: 0.35 s after it was written
    # 5 Hz however fast the tick: instants 0.0 .. 1.8 (the one at 2.0 waits for a write at 2.0).
    assert robot.link.sent == round(2.0 * ANDROS.link_rate_hz)


def test_climbing_onto_step_one_needs_the_front_flippers_raised():
    lazy = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none())
    drive(lazy, lambda t, f: ActuatorCommand(50.0), 12.0)
    assert kinds(lazy).count("flippers_not_raised") == 1
    careful = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none())
    run(careful, ScriptedClimber(careful), 15.0)
    assert careful.truth.front_axle_x_in > 0.0  # it did reach step 1
    assert "flippers_not_raised" not in kinds(careful)


def start_near_the_top(front_flipper_deg: float) -> SimulatedRobot:
    return SimulatedRobot(
        FLIGHT,
        "ascend",
        noise=SimNoise.none(),
        start_offset_in=-(FLIGHT.steps - 2) * FLIGHT.run_in,
        start_front_flipper_deg=front_flipper_deg,
    )


def test_crossing_the_apex_without_catching_is_a_nose_drop():
    dropped = start_near_the_top(0.0)
    drive(dropped, lambda t, f: ActuatorCommand(50.0), 20.0)
    assert dropped.truth.on_landing
    assert kinds(dropped) == ["nose_drop"]
    caught = start_near_the_top(-62.0)
    drive(caught, lambda t, f: ActuatorCommand(50.0), 20.0)
    assert caught.truth.on_landing
    assert kinds(caught) == []


def test_crossing_the_landing_edge_without_catching_is_a_nose_drop():
    dropped = SimulatedRobot(FLIGHT, "descend", noise=SimNoise.none(), start_offset_in=2.0)
    drive(dropped, lambda t, f: ActuatorCommand(50.0), 12.0)
    assert dropped.truth.pitch_deg < -20.0  # on the flight
    assert kinds(dropped) == ["nose_drop"]
    caught = SimulatedRobot(
        FLIGHT, "descend", noise=SimNoise.none(), start_offset_in=2.0, start_front_flipper_deg=-62.0
    )
    drive(caught, lambda t, f: ActuatorCommand(50.0), 12.0)
    assert caught.truth.pitch_deg < -10.0
    assert kinds(caught) == []


def test_skew_over_25_deg_on_the_stairs_is_a_tip_over_risk():
    mid = -(FLIGHT.steps // 2) * FLIGHT.run_in
    for kick, expected in ((30.0, ["tip_over_risk"]), (-30.0, ["tip_over_risk"]), (20.0, [])):
        robot = SimulatedRobot(
            FLIGHT,
            "ascend",
            noise=SimNoise.none(),
            start_offset_in=mid,
            disturbances=[YawSlip(kick, at_t=1.0)],
        )
        drive(robot, lambda t, f: ActuatorCommand(20.0), 3.0)
        assert kinds(robot) == expected, kick
        assert math.isclose(robot.truth.skew_deg, kick)
    # The same skew on the floor is no hazard.
    floor = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), disturbances=[YawSlip(40.0, at_t=0.5)])
    drive(floor, lambda t, f: STOP, 2.0)
    assert kinds(floor) == []


def test_a_flipper_driven_into_its_stop_is_a_fault():
    rammed = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none())
    drive(rammed, lambda t, f: ActuatorCommand(0.0, 0.0, 100.0, -100.0), 8.0)
    assert sorted(kinds(rammed)) == ["flipper_stop_fault", "flipper_stop_fault"]  # once each, not per tick
    assert rammed.truth.front_flipper_deg == ANDROS.flipper_max_deg
    assert rammed.truth.rear_flipper_deg == ANDROS.flipper_min_deg
    servoed = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none())
    drive(servoed, lambda t, f: ActuatorCommand(0.0, 0.0, servo_pct(80.0, f.track_front_deg)), 10.0)
    assert abs(servoed.truth.front_flipper_deg - 80.0) < 2.0
    assert kinds(servoed) == []


def test_scripted_climbs_end_clear_without_hazards():
    for direction in ("ascend", "descend"):
        robot = SimulatedRobot(FLIGHT, direction, seed=3)
        climber = ScriptedClimber(robot, catch_at=FLIGHT.steps)
        run(robot, climber, 150.0, until=lambda tr, c=climber: c.phase == "done", record=False)
        truth = robot.truth
        assert truth.left_stairs, direction
        assert truth.nosings_passed == FLIGHT.steps
        assert truth.hazards == ()
