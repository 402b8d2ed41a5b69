"""Hand-worked geometry of the simulated world (thesis appendix B, fig. 3-5)."""

from __future__ import annotations

import math

import pytest

from ipd.core.calibration import gp2d12_adc
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimNoise, SimulatedRobot

FLIGHT = StairParams(7.0, 11.0, 12, heading_deg=45.0)
BETA = math.atan2(7.0, 11.0)
H = ANDROS.ir_height_in


def robot_with_front_beam_at(q_in: float) -> SimulatedRobot:
    """An ascending robot on the flight whose front IR beam meets the stair line ``q_in`` past nosing 5."""
    x5 = 4 * FLIGHT.run_in  # nosing k is at (k - 1) * run
    foot_x = x5 + q_in * math.cos(BETA)
    centre_x = foot_x - ANDROS.ir_front_x_in * math.cos(BETA)
    front_axle_x = centre_x + ANDROS.chassis_length_in / 2 * math.cos(BETA)
    return SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=-front_axle_x)


def expected_counts(distance_in: float) -> int:
    return round(gp2d12_adc(distance_in, ANDROS.gp2d12))


def test_pitch_on_the_flight_is_atan_rise_over_run():
    robot = robot_with_front_beam_at(3.0)
    robot.read(0.0)
    assert robot.truth.pitch_deg == pytest.approx(FLIGHT.pitch_deg, abs=1e-6)
    # the TCM2-20's inclinometer reads at most its range (profile), 0.1 deg resolution
    expected = min(FLIGHT.pitch_deg, robot.profile.inclinometer_range_deg)
    assert robot.read(0.05).pitch_deg == pytest.approx(expected, abs=0.06)


@pytest.mark.parametrize(
    "q_in",
    [0.0, 3.0, 9.0, 10.0],
    ids=["over a nosing", "over a tread", "near the pocket", "over a riser"],
)
def test_ir_over_the_flight(q_in: float):
    """Beam perpendicular to the stair line, foot q past a nosing: below the line it runs on to the
    tread (q tan(beta)) or the next riser ((run - q cos(beta)) / sin(beta)), whichever comes first."""
    robot = robot_with_front_beam_at(q_in)
    frame = robot.read(0.0)
    beyond = min(q_in * math.tan(BETA), (FLIGHT.run_in - q_in * math.cos(BETA)) / math.sin(BETA))
    assert frame.ir_front_adc == expected_counts(H + beyond)


def test_ir_over_a_nosing_reads_the_mounting_height():
    frame = robot_with_front_beam_at(0.0).read(0.0)
    assert frame.ir_front_adc == expected_counts(H)
    # The rear sensor, 1 in behind, is over the tread below nosing 4's stair line segment.
    q_rear = FLIGHT.step_length_in - ANDROS.ir_sensor_offset_in
    beyond = min(q_rear * math.tan(BETA), (FLIGHT.run_in - q_rear * math.cos(BETA)) / math.sin(BETA))
    assert frame.ir_rear_adc == expected_counts(H + beyond)


@pytest.mark.parametrize("direction", ["ascend", "descend"])
def test_level_on_the_landing_and_the_floor(direction: str):
    # Ascent from far over the landing; descent from the landing; both must read the mounting height.
    offset = -(FLIGHT.run_in * FLIGHT.steps + 60.0) if direction == "ascend" else 40.0
    robot = SimulatedRobot(FLIGHT, direction, noise=SimNoise.none(), start_offset_in=offset)
    frame = robot.read(0.0)
    truth = robot.truth
    assert truth.on_landing and not truth.on_floor
    assert truth.pitch_deg == pytest.approx(0.0, abs=1e-9)
    assert truth.z_in == pytest.approx(FLIGHT.rise_in * FLIGHT.steps)
    assert frame.ir_front_adc == frame.ir_rear_adc == expected_counts(H)
    floor = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=24.0)
    assert floor.read(0.0).ir_front_adc == expected_counts(H)
    assert floor.truth.on_floor and floor.truth.pitch_deg == 0.0


def test_start_poses_and_heading():
    up = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=24.0)
    assert up.truth.front_axle_x_in == pytest.approx(-24.0)
    down = SimulatedRobot(FLIGHT, "descend", noise=SimNoise.none(), start_offset_in=10.0)
    assert down.truth.front_axle_x_in == pytest.approx(down.stair.landing_x_in + 10.0)
    assert down.truth.rear_axle_x_in > down.truth.front_axle_x_in  # facing down the flight
    assert down.read(0.0).heading_deg == pytest.approx(45.0)
    assert down.truth.skew_deg == 0.0


def test_heading_is_wrapped_and_skew_shortens_progress():
    from ipd.core.frames import ActuatorCommand

    straight = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=200.0)
    skewed = SimulatedRobot(
        FLIGHT, "ascend", noise=SimNoise.none(), start_offset_in=200.0, start_heading_deg=45.0 + 60.0
    )
    for robot in (straight, skewed):
        for i in range(41):
            robot.read(i / 20)
            robot.write(ActuatorCommand(100.0), i / 20)
    moved_straight = straight.truth.x_in + 200.0 + 20.0
    moved_skewed = skewed.truth.x_in + 200.0 + 20.0
    assert moved_skewed == pytest.approx(moved_straight * math.cos(math.radians(60.0)))
    spin = SimulatedRobot(FLIGHT, "ascend", noise=SimNoise.none(), start_heading_deg=350.0)
    for i in range(41):
        spin.read(i / 20)
        spin.write(ActuatorCommand(0.0, 100.0), i / 20)
    heading = spin.read(2.05).heading_deg
    assert 0.0 <= heading < 360.0
    assert spin.truth.heading_deg == pytest.approx((350.0 + 30.0 * (2.05 - 0.2)) % 360.0)
