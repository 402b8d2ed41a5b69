"""World B (issue 13): the Andros on a flight in MuJoCo, behind the same ``Hardware`` interface.

Behaviour only: the robot stands, drives, climbs and descends under the scripted harness of the
kinematic world, its sensors read like the hardware, and each hazard fires in a case built for it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import mujoco
import pytest

from ipd.core.calibration import gp2d12_distance_in
from ipd.core.frames import STOP, ActuatorCommand
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.base import Hardware
from ipd.hardware.sim import LinearSlip, SimNoise, YawSlip, make_world
from ipd.hardware.sim.physics import PhysicsRobot, StairOptions
from ipd.hardware.sim.physics.model import contact_friction, groove_tilt_rad, layout
from ipd.hardware.sim.physics.stairs import IN, Flight
from ipd.hardware.sim.scripted import ScriptedClimber, run

FLIGHT = StairParams(7.0, 11.0, 3, heading_deg=90.0)


def drive(robot: PhysicsRobot, cmd: ActuatorCommand, t0: float, t1: float) -> float:
    """Tick the robot at 20 Hz from ``t0`` to ``t1`` writing ``cmd``; returns ``t1``."""
    k0, k1 = round(t0 * 20), round(t1 * 20)
    for k in range(k0, k1 + 1):
        robot.read(k / 20)
        robot.write(cmd, k / 20)
    return t1


def kinds(robot: PhysicsRobot) -> set[str]:
    return {h.kind for h in robot.hazards}


def test_it_is_hardware_and_make_world_builds_both_worlds():
    robot = make_world("physics", FLIGHT, "ascend", seed=1)
    assert isinstance(robot, PhysicsRobot)
    assert isinstance(robot, Hardware)
    assert type(make_world("kinematic", FLIGHT, "ascend")).__name__ == "SimulatedRobot"
    with pytest.raises(ValueError, match="world must be one of"):
        make_world("cartoon", FLIGHT, "ascend")


def test_the_model_comes_from_the_profile():
    """No second copy of the numbers: a shorter robot gets a shorter wheel row and a lighter one less mass."""
    short = dataclasses.replace(ANDROS, chassis_length_in=30.0, mass_lb=400.0)
    a, b = PhysicsRobot(FLIGHT, "ascend"), PhysicsRobot(FLIGHT, "ascend", profile=short)
    assert layout(short).half_length_in == 15.0
    assert max(layout(short).main_wheels_x_in) == pytest.approx(15.0)
    lb = 0.45359237
    assert sum(a.m.body_mass) == pytest.approx(ANDROS.mass_lb * lb, rel=1e-5)
    assert sum(b.m.body_mass) == pytest.approx(400.0 * lb, rel=1e-5)
    front = mujoco.mj_name2id(a.m, mujoco.mjtObj.mjOBJ_JOINT, "front")
    assert math.degrees(a.m.jnt_range[front][0]) == pytest.approx(ANDROS.flipper_min_deg)
    assert math.degrees(a.m.jnt_range[front][1]) == pytest.approx(ANDROS.flipper_max_deg)


def test_it_stands_still_level_and_its_sensors_read_like_the_hardware():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=3)
    x0 = robot.truth.x_in
    drive(robot, STOP, 0.0, 2.0)
    frame, truth = robot.read(2.05), robot.truth
    assert abs(truth.x_in - x0) < 0.1
    assert abs(truth.pitch_deg) < 0.5 and abs(truth.skew_deg) < 0.5
    assert truth.hazards == ()
    assert truth.on_floor and not truth.on_landing and truth.nosings_passed == 0
    # The GP2D12s see the floor ir_height_in below them, through the TLC545 counts.
    for adc, inches in ((frame.ir_front_adc, frame.ir_front_in), (frame.ir_rear_adc, frame.ir_rear_in)):
        assert 150 <= adc <= 255
        assert inches == pytest.approx(gp2d12_distance_in(adc, ANDROS.gp2d12))
        assert inches == pytest.approx(ANDROS.ir_height_in, abs=0.6)
    assert frame.track_front_deg == pytest.approx(0.0, abs=1.5)
    assert frame.track_rear_deg == pytest.approx(0.0, abs=1.5)
    assert frame.heading_deg == pytest.approx(90.0, abs=3.0)
    assert frame.pitch_deg == pytest.approx(0.0, abs=1.0)
    assert frame.ir_fresh and frame.dwt_fresh and frame.compass_fresh


def test_a_command_acts_through_the_link_late_and_the_dwt_follows_the_flipper():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, noise=SimNoise.none())
    x0 = robot.truth.x_in
    drive(robot, ActuatorCommand(100.0, 0.0, 100.0, 0.0), 0.0, 0.15)
    assert abs(robot.truth.x_in - x0) < 0.05  # sampled at t = 0, acting from t = 0.2
    drive(robot, ActuatorCommand(100.0, 0.0, 100.0, 0.0), 0.2, 1.2)
    moved = robot.truth.x_in - x0
    assert 4.0 < moved < 9.0  # ~1 s at up to 8 in/s
    frame = robot.read(1.25)
    assert frame.track_front_deg == pytest.approx(robot.truth.front_flipper_deg, abs=1.0)
    assert 12.0 < robot.truth.front_flipper_deg < 22.0  # ~1 s at 20 deg/s


def test_the_tcm2_tilt_errs_while_the_chassis_accelerates():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, noise=SimNoise.none(), start_offset_in=48.0)
    drive(robot, STOP, 0.0, 0.5)
    worst = 0.0
    for k in range(11, 30):  # full speed from standstill, acting at 0.6 s
        t = k / 20
        frame = robot.read(t)
        robot.write(ActuatorCommand(100.0, 0.0, 0.0, 0.0), t)
        worst = max(worst, abs(frame.pitch_deg - robot.truth.pitch_deg))
    assert worst > 1.0  # the fluid inclinometer reads the specific force, not gravity alone
    drive(robot, STOP, 1.5, 4.0)
    frame = robot.read(4.05)
    assert frame.pitch_deg == pytest.approx(robot.truth.pitch_deg, abs=0.3)


def test_skid_steer_turns_in_place_near_the_embedded_controllers_rate():
    """The belts scrub sideways (mu_t < mu): 100 % rotation turns clockwise within a factor 1.5 of
    the profile's max_turn_rate_deg_s, as a real skid-steered robot does, not pinned by friction."""
    open_floor = StairOptions(left="open", right="open")
    robot = PhysicsRobot(
        FLIGHT, "ascend", seed=1, noise=SimNoise.none(), start_offset_in=60.0, options=open_floor
    )
    drive(robot, ActuatorCommand(0.0, 100.0, 0.0, 0.0), 0.0, 2.0)  # link delay and the belts' ramp
    s1 = robot.truth.skew_deg
    drive(robot, ActuatorCommand(0.0, 100.0, 0.0, 0.0), 2.05, 5.0)
    rate = (robot.truth.skew_deg - s1) / 3.0
    assert ANDROS.max_turn_rate_deg_s / 1.5 < rate < ANDROS.max_turn_rate_deg_s * 1.5


def test_a_skewed_start_on_the_landing_stands_clear_of_the_walls():
    robot = PhysicsRobot(FLIGHT, "descend", seed=1, start_heading_deg=FLIGHT.heading_deg + 75.0)
    drive(robot, STOP, 0.0, 1.0)
    assert not kinds(robot) and robot.truth.on_landing


@pytest.mark.slow
def test_it_descends_a_flight_under_the_scripted_drive():
    robot = PhysicsRobot(FLIGHT, "descend", seed=2)
    climber = ScriptedClimber(robot)
    run(robot, climber, 60.0, until=lambda tr: climber.phase == "done", record=False)
    truth = robot.truth
    assert climber.phase == "done"
    assert truth.nosings_passed == 3 and truth.on_floor and truth.left_stairs
    assert not kinds(robot) & {"fall", "tip_over"}


@pytest.mark.slow
def test_it_climbs_a_flight_under_the_scripted_drive():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=2)
    climber = ScriptedClimber(robot, catch_deg=-45.0)
    ticks = run(robot, climber, 60.0, until=lambda tr: climber.phase == "done", record=True)
    truth = robot.truth
    assert climber.phase == "done"
    assert truth.nosings_passed == 3 and truth.on_landing and truth.left_stairs
    assert max(t.truth.pitch_deg for t in ticks) == pytest.approx(FLIGHT.pitch_deg, abs=5.0)  # the stair line
    # The front beam's foot crossed each nosing, and its counts swung as it did.
    assert max(t.truth.ir_nosings_passed for t in ticks) == 3
    counts = [t.frame.ir_front_adc for t in ticks]
    assert max(counts) - min(counts) > 60
    assert not kinds(robot) & {"fall", "tip_over", "riser_strike"}
    # the TCM2-20's inclinometer reads the 32.5 deg stair line as its +20 deg limit (profile)
    limit = ANDROS.inclinometer_range_deg
    steep = [t.frame.pitch_deg for t in ticks if t.truth.pitch_deg > limit + 5.0]
    assert steep and all(p == pytest.approx(limit) for p in steep)


def test_the_wheel_rows_contacts_carry_a_belts_traction_through_their_grooves():
    tilt = groove_tilt_rad(ANDROS)
    assert math.degrees(tilt) == pytest.approx(9.59, abs=0.01)  # 3 in wheels every 1 in
    robot = PhysicsRobot(FLIGHT, "ascend", options=StairOptions(friction=0.8))
    tread = robot.m.geom("tread2").friction[0]
    assert tread == pytest.approx(math.tan(math.atan(0.8) + tilt), rel=1e-5)
    assert contact_friction(0.6, ANDROS) < contact_friction(1.2, ANDROS)  # the draw's order is kept


@pytest.mark.slow
def test_a_steep_flight_is_climbed_where_a_belts_traction_holds():
    """8.5 / 9 is 43.4 deg: a belt of traction 1.0 climbs it (tan 0.95); a wheel row given only
    mu 1.0 stalled in a groove (it needs tan(43.4 + 9.6 deg) = 1.33)."""
    steep = StairParams(8.5, 9.0, 3, heading_deg=90.0)
    robot = PhysicsRobot(steep, "ascend", seed=2, options=StairOptions(friction=1.0))
    climber = ScriptedClimber(robot, catch_deg=-45.0)
    run(robot, climber, 90.0, until=lambda tr: climber.phase == "done")
    assert climber.phase == "done"
    assert robot.truth.nosings_passed == 3 and robot.truth.on_landing


def test_flippers_in_line_butt_riser_one_and_the_tracks_slip():
    """Driven into riser 1 with the flippers in line, the flipper belts hit its face harder than the
    drive can press quasi-statically (a strike), and the belts slip more than half a tread's travel."""
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=20.0)
    drive(robot, ActuatorCommand(60.0, 0.0, 0.0, 0.0), 0.0, 6.0)
    found = kinds(robot)
    assert "riser_strike" in found
    assert "track_slip" in found
    strike = next(h for h in robot.hazards if h.kind == "riser_strike")
    assert "front flipper" in strike.detail and "riser1" in strike.detail


def test_a_flipper_hitting_a_riser_is_a_strike_above_what_the_drive_can_press():
    """The strike line is both tracks' drive force plus the weight's share a slope can turn onto a face
    (level: 2 x track_drive_force_n). Rolling into riser 1 at 1 m/s the flipper tips hit it far above
    that. (A climb's press below it: test_the_controllers_climb_presses_nosing_faces_without_a_strike.)"""
    limit = 2.0 * ANDROS.track_drive_force_n
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=17.0)  # flipper tips 1 in from riser 1
    assert robot.strike_limit_n(0.0) == pytest.approx(limit)
    assert robot.strike_limit_n(math.radians(45.0)) == pytest.approx(limit + robot._weight_n / 2.0)
    robot.read(0.0)
    robot.d.qvel[0] = 1.0  # m/s towards the flight
    drive(robot, STOP, 0.0, 1.0)
    strikes = [h for h in robot.hazards if h.kind == "riser_strike"]
    assert len(strikes) == 1 and "front flipper" in strikes[0].detail and "riser1" in strikes[0].detail
    assert robot.max_face_n["front flipper"] > 2.0 * limit


@pytest.mark.slow
def test_the_controllers_climb_presses_nosing_faces_without_a_strike():
    """Today's controller climbing a 7/11 flight presses the nosings' faces with the belts harder than
    half the robot's weight (how a track climbs an edge), below what the drive can press: no strike."""
    from ipd.service.simulate import run_behavior

    seen: list[PhysicsRobot] = []
    summary = run_behavior(
        "ascend", StairParams(7.0, 11.0, 6, 0.0), seed=3, world="physics",
        observer=lambda tick: seen.append(tick.robot) if not seen else None,
    )  # fmt: skip
    robot = seen[0]
    assert summary["result"] == "SUCCESS" and summary["steps_counted"] == 6
    assert "riser_strike" not in {h["kind"] for h in summary["hazards"]}
    assert robot._weight_n / 2.0 < robot.max_face_n["main tracks"] < 2.0 * ANDROS.track_drive_force_n


def test_at_a_crawl_the_belts_are_judged_over_a_tread_run_and_do_not_slip():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=60.0, noise=SimNoise.none())
    x0 = robot.truth.x_in
    drive(robot, ActuatorCommand(15.0, 0.0, 0.0, 0.0), 0.0, 12.0)  # 1.2 in/s: one 11 in run in 9 s
    assert robot.truth.x_in - x0 > FLIGHT.run_in
    assert "track_slip" not in kinds(robot)


def test_a_slide_carries_the_robot_down_at_its_speed_and_is_not_a_track_slip():
    """A LinearSlip: the tracks lose traction, the commanded drive moves nothing and the robot goes
    down the flight (backwards on an ascent) ``steps * run`` at ``speed_in_s``."""
    slide = LinearSlip(1.0, at_t=1.0, speed_in_s=6.0)
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=60.0, disturbances=[slide])
    xs = []
    for k in range(0, 20 * 5):
        robot.read(k / 20)
        robot.write(ActuatorCommand(50.0, 0.0, 0.0, 0.0), k / 20)
        xs.append(robot.truth.x_in)
    start, lowest = xs[20], min(xs)
    assert start - lowest == pytest.approx(FLIGHT.run_in, abs=1.0)  # slid one run back, driven forward
    assert (xs[30] - xs[50]) / 1.0 == pytest.approx(slide.speed_in_s, rel=0.1)  # at the slide's speed
    assert xs[-1] > lowest + 2.0  # traction back: it drives forward again
    assert not kinds(robot)


def test_a_yaw_slip_turns_the_robot_at_the_turn_rate_not_in_one_jump():
    kick = YawSlip(-12.0, at_t=1.0)
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=60.0, disturbances=[kick])
    skews = []
    for k in range(0, 20 * 3):
        robot.read(k / 20)
        robot.write(ActuatorCommand(30.0, 0.0, 0.0, 0.0), k / 20)
        skews.append(robot.truth.skew_deg)
    assert skews[-1] == pytest.approx(kick.deg, abs=3.0)
    steps = [abs(b - a) for a, b in itertools.pairwise(skews)]
    assert max(steps) < ANDROS.max_turn_rate_deg_s / 20 * 1.5  # a turn at the profile's rate
    assert not kinds(robot)


def test_a_drop_without_contact_is_a_fall():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=48.0)
    drive(robot, STOP, 0.0, 0.5)
    assert "fall" not in kinds(robot)
    robot.d.qpos[2] += 10.0 * IN  # lifted 10 in: it drops through the air
    mujoco.mj_forward(robot.m, robot.d)
    drive(robot, STOP, 0.55, 1.5)
    assert "fall" in kinds(robot)


def test_rolled_past_the_static_limit_is_a_tip_over():
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=48.0)
    drive(robot, STOP, 0.0, 0.5)
    assert "tip_over" not in kinds(robot)
    a = math.radians(70.0)  # on its side
    q = robot.d.qpos[3:7].copy()
    out = q.copy()
    mujoco.mju_mulQuat(out, q, [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0])
    robot.d.qpos[3:7] = out
    robot.d.qpos[2] += 12.0 * IN
    mujoco.mj_forward(robot.m, robot.d)
    drive(robot, STOP, 0.55, 2.0)
    assert "tip_over" in kinds(robot)


def test_a_weak_flipper_motor_stalls_lifting_the_robot_and_a_stop_is_a_stop_fault():
    weak = dataclasses.replace(ANDROS, flipper_torque_limit_nm=150.0)
    robot = PhysicsRobot(FLIGHT, "ascend", profile=weak, seed=1, start_offset_in=48.0)
    drive(robot, ActuatorCommand(0.0, 0.0, -100.0, 0.0), 0.0, 3.0)  # front tips pushed into the floor
    assert "flipper_stall" in kinds(robot)
    robot = PhysicsRobot(FLIGHT, "ascend", seed=1, start_offset_in=48.0, start_front_flipper_deg=80.0)
    drive(robot, ActuatorCommand(0.0, 0.0, 100.0, 0.0), 0.0, 1.5)
    assert "flipper_stop_fault" in kinds(robot)
    assert robot.truth.front_flipper_deg == pytest.approx(ANDROS.flipper_max_deg, abs=1.5)


def test_the_flight_has_overhang_rounded_nosings_and_open_sides():
    plain = Flight(FLIGHT, StairOptions())
    real = Flight(FLIGHT, StairOptions(overhang_in=1.25, nosing_radius_in=0.5, left="open"))
    assert real.nosing_x_in(2) == pytest.approx(plain.nosing_x_in(2) - 1.25)
    names = {g[0] for g in real.geoms()}
    assert {"nosing1", "nosing3", "wall_right"} <= names and "wall_left" not in names
    assert not any(n.startswith("nosing") for n, *_ in plain.geoms())
    robot = PhysicsRobot(StairParams(7.25, 10.5, 3), "ascend", options=StairOptions(overhang_in=1.0))
    assert robot.stair.landing_x_in == pytest.approx(2 * 10.5 - 1.0)  # fractional rise and run
    for bad in (dict(overhang_in=2.0), dict(nosing_radius_in=1.0), dict(friction=0.0), dict(left="cliff")):
        with pytest.raises(ValueError):
            StairOptions(**bad)
