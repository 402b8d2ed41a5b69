"""``PhysicsRobot``: the Andros on a flight in MuJoCo, behind the ``Hardware`` interface (issue 13).

World B beside the kinematic world of ``ipd.hardware.sim.world``, with the same constructor
arguments, the same ``GroundTruth`` / ``Hazard`` and the same sensor forms, so every loop, summary
and campaign that drives ``SimulatedRobot`` drives this unchanged. ``read(t)`` steps the physics on
the virtual clock to ``t`` and samples the sensors; ``write(cmd, t)`` hands the command to the
Andros link of ``hardware/sim/link.py`` (5 Hz, 0.2 s late). Hazards are judged from the physics
state (contacts, forces, poses): docs/physics_world.md says how and why each threshold.
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Sequence
from typing import Literal

import mujoco
import numpy as np

from ipd.core.calibration import adc_to_volts, dwt_angle_deg, dwt_volts, gp2d12_distance_in, volts_to_adc
from ipd.core.frames import NEVER, ActuatorCommand, SensorFrame
from ipd.core.ir_model import GP2D12Model
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import Staircase, StairParams
from ipd.hardware.sim.link import ActuationLink
from ipd.hardware.sim.noise import Disturbance, LinearSlip, SensorDropout, SimNoise, YawSlip
from ipd.hardware.sim.physics import model
from ipd.hardware.sim.physics.stairs import IN, Flight, StairOptions
from ipd.hardware.sim.world import GroundTruth, Hazard, ScalarRng

G = 9.81
_COMPASS_HZ = 20.0  # thesis 2.3.3
_IR_MAX_RANGE_IN = 40.0  # beyond the GP2D12's 80 cm: "nothing in range"
# TCM2 tilt: a fluid inclinometer reads the direction of specific force (gravity less acceleration),
# so it errs while the chassis accelerates; its fluid settles with ~0.1 s time constant (estimate).
TILT_TAU_S = 0.1
SETTLE_S = 1.0  # the robot is dropped 0.1 in above its start surface and settles this long, brakes on

# Hazard thresholds (docs/physics_world.md says why each).
FALL_DROP_IN = 2.0  # issue 13: a drop of more than 2 in with no contact
TIP_DWELL_S = 0.25  # centre of mass beside the support polygon this long: rolling over, not a bounce
STRIKE_NORMAL_MAX_Z = math.sin(math.radians(20.0))  # a contact normal within 20 deg of horizontal
# A strike is a face force the robot cannot press quasi-statically. Standing or driving slowly, a
# horizontal push on a face is carried by the belts' traction, at most both tracks' drive force
# (2 x ``track_drive_force_n``), plus what a slope turns of the weight onto the face: resting on a
# slope at pitch theta the weight's share along it is W sin(theta), of which cos(theta) is horizontal,
# W sin(theta) cos(theta) (W / 2 at most, at 45 deg). A face force above that needs the robot's
# momentum (an impact) or more push than the motors have; a climb's press on a nosing's face, how a
# track climbs, stays below it.
_STRIKE_DRIVE_SIDES = 2.0
# Track slip: how far the loaded belts slid over what they touch (at their contacts, every physics
# step), judged over one tread run of belt travel (the flight's own period): climbing or descending,
# the belts meet one nosing per run and slip for a moment over it, so a window of one run averages
# over a whole nosing at any belt speed (at crawl speed a fixed 1 s window saw under 2 in of belt, a
# fraction of one nosing's lurch).
SLIP_THRESHOLD = 0.5  # the belts slid more than half their travel
SLIP_MIN_PCT = 10.0  # below 10 % drive the belt speed is too small to judge
STALL_DWELL_S = 0.25  # a flipper servo above the motor's torque limit this long: stalled
# A LinearSlip slides the robot down the flight at its ``speed_in_s``: the belts lose traction, so
# the commanded drive moves nothing (it still counts as belt travel); the belts carry the robot down
# the nosings at the slide's speed, contacts and all. Give up after this long a step (a stuck slide).
SLIDE_GIVE_UP_S_PER_STEP = 3.0
# A YawSlip turns the robot at the profile's turn rate (a motion, not a pose jump); give up after this
# long per degree plus as long again (the turn meets a wall).
TURN_GIVE_UP_S = 0.1
_NONE4 = (None, None, None, None)


_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


class PhysicsUnstable(RuntimeError):
    """The integrator diverged (MuJoCo's bad-acceleration warning); the world cannot go on."""


def _wrap180(a: float) -> float:
    a = math.fmod(a + 180.0, 360.0)
    if a <= 0.0:
        a += 360.0
    return a - 180.0


class PhysicsRobot:
    """An Andros on a flight in MuJoCo. Arguments as ``SimulatedRobot``'s, plus ``options`` for the
    flight's real-world features (``StairOptions``)."""

    def __init__(
        self,
        params: StairParams,
        direction: Literal["ascend", "descend"],
        profile: PlatformProfile = ANDROS,
        seed: int = 0,
        start_offset_in: float = 24.0,
        start_heading_deg: float | None = None,
        noise: SimNoise | None = None,
        disturbances: Sequence[Disturbance] = (),
        start_front_flipper_deg: float = 0.0,
        start_rear_flipper_deg: float = 0.0,
        options: StairOptions | None = None,
    ) -> None:
        if direction not in ("ascend", "descend"):
            raise ValueError(f"direction must be 'ascend' or 'descend', not {direction!r}")
        self.params = params
        self.direction = direction
        self.profile = profile
        self.noise = noise if noise is not None else SimNoise()
        self.options = options if options is not None else StairOptions()
        self.facing = 1 if direction == "ascend" else -1
        lay = model.layout(profile)
        self.layout = lay
        reach = start_offset_in + profile.chassis_length_in + profile.flipper_length_in + 12.0
        opts = self.options
        if self.facing == -1 and opts.landing_depth_in < reach:  # the start pose must be on the landing
            opts = StairOptions(**{**_asdict(opts), "landing_depth_in": reach})
        self.flight = Flight(params, opts)
        # The nosing line as a ``Staircase`` (nosing k at its leading edge), for harnesses that ask
        # where the landing edge is; the solid geometry is ``flight``.
        self.stair = Staircase(params.rise_in, params.run_in, params.steps, x0_in=-opts.overhang_in)
        self.xml = model.world_mjcf(profile, self.flight)
        self.m = mujoco.MjModel.from_xml_string(self.xml)
        self.d = mujoco.MjData(self.m)
        self._ids()
        self._flipper_cmd = {"front": 0.0, "rear": 0.0}
        self.link = ActuationLink(profile.link_rate_hz, profile.actuation_lag_s)
        self._heading0 = float(params.heading_deg)
        self._yaw0 = 0.0 if self.facing == 1 else math.pi
        skew0 = 0.0 if start_heading_deg is None else _wrap180(start_heading_deg - params.heading_deg)
        self._place(start_offset_in, skew0, start_front_flipper_deg, start_rear_flipper_deg)
        # Seeded randomness: one stream per IR sensor, one for the rest (as the kinematic world).
        ss = np.random.SeedSequence(seed)
        s_front, s_rear, s_misc = (int(c.generate_state(1)[0]) for c in ss.spawn(3))
        ir_noise = self.noise.ir()
        self._ir_front = GP2D12Model(profile.gp2d12, ir_noise, ScalarRng(s_front))  # type: ignore[arg-type]
        self._ir_rear = GP2D12Model(profile.gp2d12, ir_noise, ScalarRng(s_rear))  # type: ignore[arg-type]
        self._rng = random.Random(s_misc)
        self._yaw = [d for d in disturbances if isinstance(d, YawSlip)]
        self._slips = [d for d in disturbances if isinstance(d, LinearSlip)]
        self._dropouts = [d for d in disturbances if isinstance(d, SensorDropout)]
        for d in (*self._yaw, *self._slips):
            if (d.at_t is None) == (d.at_step is None):
                raise ValueError(f"{d!r}: give exactly one of at_t, at_step")
        self._slide: tuple[float, float, float, float] | None = None  # (start x, distance, speed, give up)
        self._turn: tuple[float, float, float] | None = None  # (start yaw, turn + clockwise, give up), rad
        self._t = 0.0
        self._step = 0  # physics steps since t = 0
        self._started = False
        self._odometer = 0.0
        self._truth: GroundTruth | None = None
        self._hazards: list[Hazard] = []
        self._last: dict[str, float] = {"ir": -NEVER, "dwt": -NEVER, "compass": -NEVER}
        self._ir_vals: tuple[int, int, float, float] | None = None
        self._dwt_vals: tuple[float, float, float, float] | None = None
        self._compass_vals: tuple[float, float, float] | None = None
        self._compass_k = 0
        self._f_lp = np.array([0.0, 0.0, G])  # the TCM2's filtered specific force, world frame
        self._v_prev = self.d.qvel[0:3].copy()
        self._t_prev = 0.0
        # Hazard state.
        self._air_z: float | None = None
        self._support_hist: deque[tuple[float, np.ndarray]] = deque()  # (tick, contact points x, y)
        self._tick_support: list[np.ndarray] = []  # this tick's steps' contact points
        self._tipped = False
        self._striking: set[str] = set()
        self._stall_since: dict[str, float | None] = {"front": None, "rear": None}
        self._stalled = {"front": False, "rear": False}
        self._slip_hist: deque[tuple[float, float, float, float]] = deque()  # (t, belt, slid, sign)
        self._belt_in = 0.0  # commanded belt travel while the belts bear load, inches
        self._slid_in = 0.0  # ... and how far the loaded belt slid over the stairs meanwhile
        self._slipping = False
        self.max_face_n: dict[str, float] = {}  # the largest face force each part pressed, N
        self.contacts = 0

    # --- construction -------------------------------------------------------------------------------
    def _ids(self) -> None:
        m = self.m
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i) or ""  # noqa: E731
        self._chassis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self._ff_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "front_flipper")
        self._rf_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rear_flipper")
        robot_bodies = {i for i in range(m.nbody) if i == self._chassis or m.body_rootid[i] == self._chassis}
        self._robot_geom = np.array([m.geom_bodyid[g] in robot_bodies for g in range(m.ngeom)])
        self._geom_name = [name(mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)]
        self._part = [_part_of(n) for n in self._geom_name]
        self._part_idx = np.array([_PARTS.index(p) for p in self._part])
        self._belt_geom = {
            part: self._robot_geom & (self._part_idx == _PARTS.index(part))
            for part in ("main tracks", "front flipper", "rear flipper")
        }
        self._face_geom = np.array(
            [not self._robot_geom[g] and self._geom_name[g] != "floor" for g in range(m.ngeom)]
        )
        self._face_peak = np.zeros(len(_PARTS) * m.ngeom)  # (part, geom) -> the tick's peak face force
        self._stair_geoms = [
            g for g in range(m.ngeom) if not self._robot_geom[g] and self._geom_name[g] not in ("floor", "")
        ]
        self._jnt = {
            n: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in ("front", "rear")
        }
        self._jdof = {
            n: m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in ("front", "rear")
        }
        self._act = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ("front", "rear")}
        # The wheels' sideways-roll angles: a sphere looks the same at any, so each tick they are set
        # back to zero, keeping the axle (the drive direction) in the chassis's xz plane.
        self._scrub = np.array(
            [
                m.jnt_qposadr[j]
                for j in range(m.njnt)
                if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or "").endswith("_scrub")
            ],
            dtype=int,
        )
        acts = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
        self._left = np.array([i for i, a in enumerate(acts) if a[1] == "L" and a not in ("front", "rear")])
        self._right = np.array([i for i, a in enumerate(acts) if a[1] == "R" and a not in ("front", "rear")])
        self._ir_sensor = {
            s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in ("ir_front", "ir_rear")
        }
        self._ir_adr = {
            s: m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, s)]
            for s in ("ir_front", "ir_rear")
        }
        self._limits = (
            math.radians(self.profile.flipper_min_deg),
            math.radians(self.profile.flipper_max_deg),
        )
        self._weight_n = float(sum(m.body_mass)) * G

    def _place(self, offset_in: float, skew_deg: float, front_deg: float, rear_deg: float) -> None:
        """The start pose: ascent, front axle ``offset_in`` before riser 1 on the floor; descent, on
        the landing facing the edge with the front axle ``offset_in`` back from it; then settle."""
        p, d = self.profile, self.d
        half = p.chassis_length_in / 2.0
        if self.facing == 1:
            x_c = -self.flight.options.overhang_in - offset_in - half
            z_c = 0.0
        else:
            x_c = self.flight.landing_edge_x_in + offset_in + half
            z_c = self.params.steps * self.params.rise_in
        yaw = self._yaw0 - math.radians(skew_deg)
        d.qpos[0:3] = (x_c * IN, 0.0, (z_c + 0.1) * IN)
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        lo, hi = p.flipper_min_deg, p.flipper_max_deg
        d.qpos[self._jnt["front"]] = math.radians(min(max(front_deg, lo), hi))
        d.qpos[self._jnt["rear"]] = math.radians(min(max(rear_deg, lo), hi))
        d.ctrl[:] = 0.0
        mujoco.mj_step(self.m, d, nstep=round(SETTLE_S / self.m.opt.timestep))
        d.time = 0.0

    # --- the Hardware interface ---------------------------------------------------------------------
    def read(self, t: float) -> SensorFrame:
        self._advance(t)
        return self._sample(t)

    def write(self, command: ActuatorCommand, t: float) -> None:
        self._advance(t)
        self.link.latest = command.clamped()

    def close(self) -> None:
        """Nothing to release: the model lives in memory."""

    # --- stepping -------------------------------------------------------------------------------------
    def _advance(self, t: float) -> None:
        if t < self._t:
            raise ValueError(f"time went back: {t} < {self._t}")
        if not self._started:
            self._started = True
            self._t = t
            self._step = round(t / self.m.opt.timestep)
            self._t_prev = t
            self.link.start_at(t)
            self._apply(self.link.effective)
            self._trigger_time_disturbances(t)
            self._hazard_checks(t)
            return
        if t == self._t:
            return
        self._truth = None
        link = self.link
        while True:
            ts, te = link.next_sample_t(), link.next_effect_t()
            if ts < t and ts <= te:
                self._integrate(max(ts, self._t))
                link.take_sample()
                continue
            if te <= t:
                self._integrate(te)
                link.apply_due()
                self._apply(link.effective)
                continue
            break
        self._integrate(t)
        self._trigger_time_disturbances(t)
        self._trigger_step_disturbances()
        self._hazard_checks(t)

    def _integrate(self, t1: float) -> None:
        """Step the physics to ``t1`` under the effective command."""
        target = round(t1 / self.m.opt.timestep)
        n = target - self._step
        if n > 0:
            for _ in range(n):  # one step at a time: an impact lasts a few steps, less than a tick
                mujoco.mj_step(self.m, self.d)
                self._step_contacts()
            if self.d.warning[_BADQACC].number:
                # MuJoCo reset the state to the model's origin: the run is over, say so.
                raise PhysicsUnstable(f"MuJoCo reported an unstable simulation at t = {t1:.2f} s")
            self._step = target
            self.d.qpos[self._scrub] = 0.0
            v = self.link.effective.linear_x_pct * 0.01 * self.profile.max_speed_in_s
            self._odometer += abs(v) * (t1 - self._t)
        self._t = max(self._t, t1)
        if self._slide is not None:
            self._check_slide()
        if self._turn is not None:
            self._check_turn()

    def _apply(self, cmd: ActuatorCommand) -> None:
        """The Andros embedded controller: belt speeds from linear X and rotational Z (skid steer:
        the sides differ by yaw rate x gauge), flipper rates from the track commands."""
        p, d = self.profile, self.d
        v = cmd.linear_x_pct * 0.01 * p.max_speed_in_s * IN
        w = -cmd.rotational_z_pct * 0.01 * math.radians(p.max_turn_rate_deg_s)  # + clockwise = -z
        if self._slide is not None:  # no traction: the belts carry the robot down the flight
            v, w = -self.facing * self._slide[2], 0.0
        if self._turn is not None:  # a yaw slip: the robot turns at the profile's rate
            w = -math.copysign(math.radians(p.max_turn_rate_deg_s), self._turn[1])
        half_gauge = p.track_gauge_in * IN / 2.0
        r = p.track_radius_in * IN
        d.ctrl[self._left] = (v - w * half_gauge) / r
        d.ctrl[self._right] = (v + w * half_gauge) / r
        rate = math.radians(p.flipper_rate_deg_s)
        self._flipper_cmd = {
            "front": cmd.front_track_pct * 0.01 * rate,
            "rear": cmd.rear_track_pct * 0.01 * rate,
        }
        for which in ("front", "rear"):
            self._drive_flipper(which, self._flipper_cmd[which])

    def _drive_flipper(self, which: str, rate: float) -> None:
        """The flipper gear motor is a self-locking worm: it holds and drives whatever the structure
        can carry; a torque above the motor's own limit held for STALL_DWELL_S is judged a stall
        (the hazard), not simulated."""
        self.d.ctrl[self._act[which]] = rate

    # --- disturbances ---------------------------------------------------------------------------------
    def _trigger_time_disturbances(self, t: float) -> None:
        for dist in [x for x in self._yaw if x.at_t is not None and x.at_t <= t]:
            self._yaw.remove(dist)
            self._start_turn(dist.deg)
        for dist in [x for x in self._slips if x.at_t is not None and x.at_t <= t]:
            self._slips.remove(dist)
            self._start_slide(dist)

    def _trigger_step_disturbances(self) -> None:
        if not (self._yaw or self._slips):
            return
        k = self.truth.nosings_passed
        for dist in [x for x in self._yaw if x.at_step is not None and k >= x.at_step]:
            self._yaw.remove(dist)
            self._start_turn(dist.deg)
        for dist in [x for x in self._slips if x.at_step is not None and k >= x.at_step]:
            self._slips.remove(dist)
            self._start_slide(dist)

    def _start_turn(self, deg: float) -> None:
        """A heading kick (+ clockwise) as a motion: the belts lose their grip on the heading and turn
        the robot about the vertical at the profile's ``max_turn_rate_deg_s`` until it has turned
        ``deg`` (or TURN_GIVE_UP_S a degree has passed: a wall or a nosing in the way stops it), the
        commanded drive otherwise acting. A pose jump would put a 72 in robot's flipper tips 9 in
        into the side walls of a 44 in flight at 14.5 deg, and the walls throw it back."""
        _, _, yaw = self._pitch_roll_yaw()
        self._turn = (yaw, math.radians(deg), self._t + TURN_GIVE_UP_S * (1.0 + abs(deg)))
        self._apply(self.link.effective)

    def _check_turn(self) -> None:
        assert self._turn is not None
        yaw0, want, give_up = self._turn
        _, _, yaw = self._pitch_roll_yaw()
        turned = -math.radians(_wrap180(math.degrees(yaw - yaw0)))  # + clockwise
        if abs(turned) >= abs(want) or self._t >= give_up:
            self._turn = None
            self._apply(self.link.effective)

    def _start_slide(self, dist: LinearSlip) -> None:
        """A slide down the flight: the tracks lose traction, so the commanded drive moves nothing
        (it still counts as belt travel), and the belts carry the robot down the flight at the
        slide's ``speed_in_s`` until it has slid ``steps * run`` (or SLIDE_GIVE_UP_S_PER_STEP a step
        has passed); going down the nosings is physics. The kinematic world's LinearSlip is the
        same motion at the same speed."""
        self._slide = (
            float(self.d.qpos[0]),
            dist.steps * self.params.run_in * IN,
            dist.speed_in_s * IN,
            self._t + SLIDE_GIVE_UP_S_PER_STEP * dist.steps,
        )
        self._apply(self.link.effective)

    def _check_slide(self) -> None:
        assert self._slide is not None
        x0, dist, _, give_up = self._slide
        if abs(float(self.d.qpos[0]) - x0) >= dist or self._t >= give_up:
            self._slide = None
            self._apply(self.link.effective)

    # --- pose -----------------------------------------------------------------------------------------
    def _chassis_frame(self) -> tuple[np.ndarray, np.ndarray]:
        return self.d.xpos[self._chassis], self.d.xmat[self._chassis].reshape(3, 3)

    def _pitch_roll_yaw(self) -> tuple[float, float, float]:
        _, r = self._chassis_frame()
        pitch = math.asin(max(-1.0, min(1.0, r[2, 0])))
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
        return pitch, roll, yaw

    def _chassis_point(self, x_in: float, z_in: float = 0.0) -> np.ndarray:
        pos, r = self._chassis_frame()
        return pos + r @ np.array([x_in * IN, 0.0, z_in * IN])

    def _flipper_tip(self, body: int, sign: float) -> np.ndarray:
        p = self.profile
        pos, r = self.d.xpos[body], self.d.xmat[body].reshape(3, 3)
        return pos + r @ np.array([sign * p.flipper_length_in * IN, 0.0, -p.track_radius_in * IN])

    def pose_points(self) -> list[tuple[float, float]]:
        """Body polyline at the contact line in the stair frame (rear tip, rear axle, front axle,
        front tip), inches, for pictures: the same form as ``SimulatedRobot.pose_points``."""
        half = self.profile.chassis_length_in / 2.0
        pts = (
            self._flipper_tip(self._rf_body, -1.0),
            self._chassis_point(-half),
            self._chassis_point(half),
            self._flipper_tip(self._ff_body, 1.0),
        )
        return [(float(q[0]) / IN, float(q[2]) / IN) for q in pts]

    def chassis_outline(self) -> list[tuple[float, float]]:
        """The deck's side-view rectangle (x, z) in the stair frame, inches, for pictures."""
        p = self.profile
        half, b, h = (
            p.chassis_length_in / 2.0,
            p.belly_clearance_in,
            p.belly_clearance_in + p.chassis_height_in,
        )
        return [
            (float(q[0]) / IN, float(q[2]) / IN)
            for q in (self._chassis_point(x, z) for x, z in ((-half, b), (half, b), (half, h), (-half, h)))
        ]

    def ir_beams(self) -> list[tuple[float, float, float, float]]:
        """(x, z, dx, dz) of each IR sensor and its unit beam in the stair frame, for plots."""
        out = []
        for s in ("ir_front", "ir_rear"):
            sid = self._ir_sensor[s]
            pos, r = self.d.site_xpos[sid], self.d.site_xmat[sid].reshape(3, 3)
            out.append((float(pos[0]) / IN, float(pos[2]) / IN, float(r[0, 2]), float(r[2, 2])))
        return out

    def _ir_distance_in(self, site: str) -> float:
        """The site's MuJoCo rangefinder (it excludes the chassis the GP2D12 sits on); -1 = no hit."""
        dist = float(self.d.sensordata[self._ir_adr[site]]) / IN
        return dist if 0.0 <= dist <= _IR_MAX_RANGE_IN else math.inf

    # --- ground truth ---------------------------------------------------------------------------------
    @property
    def truth(self) -> GroundTruth:
        if self._truth is None:
            self._truth = self._make_truth()
        return self._truth

    @property
    def skew_deg(self) -> float:
        _, _, yaw = self._pitch_roll_yaw()
        return _wrap180(-math.degrees(yaw - self._yaw0))

    @property
    def hazards(self) -> tuple[Hazard, ...]:
        return tuple(self._hazards)

    def _passed(self, x_in: float) -> int:
        """Nosings a point at stair-frame ``x_in`` has passed in the direction the robot faced."""
        xs = self.flight.nosings_x_in()
        if self.facing == 1:
            return sum(1 for xn in xs if xn <= x_in)
        return sum(1 for xn in xs if xn >= x_in)

    def _make_truth(self) -> GroundTruth:
        p = self.profile
        half = p.chassis_length_in / 2.0
        pitch, _, _ = self._pitch_roll_yaw()
        pos, _ = self._chassis_frame()
        fa = float(self._chassis_point(half)[0]) / IN
        ra = float(self._chassis_point(-half)[0]) / IN
        xs = [q[0] for q in self.pose_points()]
        edge, first = self.flight.landing_edge_x_in, self.flight.nosing_x_in(1)
        on_landing = min(ra, fa) >= edge
        on_floor = max(ra, fa) < first
        level = abs(pitch) < math.radians(1.5)
        clear = min(xs) > edge if self.facing == 1 else max(xs) < first
        foot = self.ir_beams()[0]
        foot_x = foot[0] + foot[2] * p.ir_height_in
        return GroundTruth(
            t=self._t,
            x_in=float(pos[0]) / IN,
            z_in=float(pos[2]) / IN,
            pitch_deg=math.degrees(pitch),
            heading_deg=(self._heading0 + self.skew_deg) % 360.0,
            front_flipper_deg=math.degrees(float(self.d.qpos[self._jnt["front"]])),
            rear_flipper_deg=math.degrees(float(self.d.qpos[self._jnt["rear"]])),
            nosings_passed=self._passed(fa),
            ir_nosings_passed=self._passed(foot_x),
            on_landing=on_landing,
            on_floor=on_floor,
            left_stairs=level and clear,
            hazards=tuple(self._hazards),
            skew_deg=self.skew_deg,
            distance_travelled_in=self._odometer,
            front_axle_x_in=fa,
            rear_axle_x_in=ra,
        )

    # --- hazards --------------------------------------------------------------------------------------
    def _hazard(self, kind: str, t: float, detail: str) -> None:
        self._hazards.append(Hazard(kind, t, detail))
        self._truth = None

    def _step_contacts(self) -> None:
        """This physics step's robot contacts, kept for the tick's hazards: where they are (the
        support polygon) and each robot part's summed normal force on each stair geom through
        contacts whose normal is within 20 deg of horizontal (a face); the tick keeps the peak."""
        d = self.d
        n = d.ncon
        if n == 0:
            return
        con = d.contact
        g1, g2 = con.geom1[:n], con.geom2[:n]
        r1 = self._robot_geom[g1]
        touch = r1 != self._robot_geom[g2]
        self._tick_support.append(con.pos[:n][touch, :2].copy())
        robot, other = np.where(r1, g1, g2), np.where(r1, g2, g1)
        adr = con.efc_address[:n]
        # Belt slip: the belts' contacts' sliding speed over what they touch (the contact's two
        # tangential rows of J qvel), weighted by their load; against the commanded belt speed. The
        # flipper belts run with the main belts; a flipper's contacts count while it is not being
        # swung (a swinging flipper's tip sweeps over the tread: its motion, not the belt's slip).
        belts = self._belt_geom["main tracks"]
        for which, part in (("front", "front flipper"), ("rear", "rear flipper")):
            if self._flipper_cmd[which] == 0.0:
                belts = belts | self._belt_geom[part]
        main = touch & belts[robot] & (adr >= 0)
        if main.any():
            a = adr[main]
            fn = d.efc_force[a]
            load = float(fn.sum())
            if load > 0.0:
                sliding = np.hypot(d.efc_vel[a + 1], d.efc_vel[a + 2])
                dt = self.m.opt.timestep
                self._slid_in += float(fn @ sliding) / load * dt / IN
                cmd = self.link.effective
                self._belt_in += abs(cmd.linear_x_pct) * 0.01 * self.profile.max_speed_in_s * dt
        ok = touch & self._face_geom[other] & (adr >= 0)
        ok &= np.abs(con.frame[:n, 2]) < STRIKE_NORMAL_MAX_Z
        if not ok.any():
            return
        key = self._part_idx[robot[ok]] * self.m.ngeom + other[ok]
        sums = np.bincount(key, weights=d.efc_force[adr[ok]], minlength=self._face_peak.size)
        np.maximum(self._face_peak, sums, out=self._face_peak)

    def _hazard_checks(self, t: float) -> None:
        m, d = self.m, self.d
        n = d.ncon
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        pitch, roll, _ = self._pitch_roll_yaw()
        strike_limit = self.strike_limit_n(pitch)
        striking: set[str] = set()
        touch = self._robot_geom[g1] != self._robot_geom[g2]
        touching = int(np.count_nonzero(touch))  # robot-stair contacts now
        if not self._tick_support:  # the first tick steps nothing: its own state
            self._step_contacts()
        pushes: dict[tuple[str, str], float] = {}
        for k in np.flatnonzero(self._face_peak > 0.0):
            part, face = _PARTS[k // m.ngeom], self._geom_name[k % m.ngeom]
            pushes[(part, face)] = float(self._face_peak[k])
        self._face_peak[:] = 0.0
        for (part, face), f in pushes.items():
            self.max_face_n[part] = max(self.max_face_n.get(part, 0.0), f)
            if f > strike_limit:
                striking.add(part)
                if part not in self._striking:
                    self._hazard(
                        "riser_strike",
                        t,
                        f"{part} pressed {f:.0f} N on {face}'s face (limit {strike_limit:.0f} N)",
                    )
        self._striking = striking
        self.contacts = touching
        z = float(d.qpos[2]) / IN
        # Fall: no contact at all, and the chassis has dropped > 2 in since contact was lost.
        if not touching:
            if self._air_z is None:
                self._air_z = max(z, self._z_prev) if hasattr(self, "_z_prev") else z
            elif self._air_z - z > FALL_DROP_IN and self._air_z != math.inf:
                self._hazard("fall", t, f"dropped {self._air_z - z:.1f} in with no contact")
                self._air_z = math.inf  # once per flight through the air
        else:
            self._air_z = None
        self._z_prev = z
        # Tip-over: roll/pitch past the static limits, or the centre of mass outside the support.
        p = self.profile
        roll_lim = math.atan2(p.track_gauge_in / 2.0, p.com_height_in)
        pitch_lim = math.atan2(p.chassis_length_in / 2.0 + p.flipper_length_in, p.com_height_in)
        com = d.subtree_com[self._chassis]
        # The support polygon is every contact the robot made at every physics step of the last
        # TIP_DWELL_S, not the tick's: a loaded belt pair resting on both belts chatters in and out of
        # contact on one of them from step to step (0.1 in of lift is 0.3 deg of roll), a robot
        # bouncing over nosings has steps with no contact at all, and a tick is one step in 4.
        hist = self._support_hist
        hist.append((t, np.concatenate(self._tick_support) if self._tick_support else np.zeros((0, 2))))
        self._tick_support = []
        while t - hist[0][0] > TIP_DWELL_S + 1e-9:
            hist.popleft()
        seen = np.concatenate([pts for _, pts in hist])
        full = t - hist[0][0] >= TIP_DWELL_S - 1e-9
        dwelt = full and len(seen) > 0 and self._com_outside_sideways(seen, com)
        over = abs(roll) > roll_lim or abs(pitch) > pitch_lim
        if (over or dwelt) and not self._tipped:
            why = (
                f"roll {math.degrees(roll):+.0f} deg, pitch {math.degrees(pitch):+.0f} deg past the static "
                f"limits ({math.degrees(roll_lim):.0f} / {math.degrees(pitch_lim):.0f} deg)"
                if over
                else f"centre of mass beside every contact of the last {TIP_DWELL_S} s"
            )
            self._hazard("tip_over", t, why)
        self._tipped = over or dwelt
        # Flippers: driven into a mechanical stop, or needing more than the motor's torque.
        for which in ("front", "rear"):
            act, q = self._act[which], float(d.qpos[self._jnt[which]])
            want = self._flipper_cmd[which]
            at_stop = (q <= self._limits[0] + 0.01 and want < 0.0) or (
                q >= self._limits[1] - 0.01 and want > 0.0
            )
            over = want != 0.0 and abs(float(d.actuator_force[act])) > p.flipper_torque_limit_nm
            if at_stop:
                if not self._stalled[which]:
                    self._stalled[which] = True
                    self._hazard(
                        "flipper_stop_fault",
                        t,
                        f"{which} flipper driven into its stop ({math.degrees(q):+.0f} deg)",
                    )
                continue
            if not over:
                self._stall_since[which] = None
                self._stalled[which] = False
                continue
            since = self._stall_since[which]
            if since is None:
                self._stall_since[which] = t
            elif t - since >= STALL_DWELL_S and not self._stalled[which]:
                self._stalled[which] = True
                self._hazard(
                    "flipper_stall",
                    t,
                    f"{which} flipper needed {abs(float(d.actuator_force[act])):.0f} N m "
                    f"for {STALL_DWELL_S} s at "
                    f"{math.degrees(q):+.0f} deg (motor limit {p.flipper_torque_limit_nm:.0f} N m)",
                )
        # Track slip over the last tread run of straight driving (not while a LinearSlip slides the
        # robot: that traction loss is the disturbance, not the drive's).
        cmd = self.link.effective
        sign = 1.0 if cmd.linear_x_pct > 0 else -1.0
        straight = abs(cmd.linear_x_pct) >= SLIP_MIN_PCT and cmd.rotational_z_pct == 0.0
        straight = straight and self._slide is None and self._turn is None
        hist = self._slip_hist
        if not straight or (hist and hist[-1][3] != sign):
            hist.clear()
        if not straight:
            return
        hist.append((t, self._belt_in, self._slid_in, sign))
        window = self.params.run_in
        while len(hist) > 2 and self._belt_in - hist[1][1] >= window:
            hist.popleft()
        t0, belt0, slid0, _ = hist[0]
        travel, slid = self._belt_in - belt0, self._slid_in - slid0
        if travel < window:
            return
        slip = slid / travel
        if slip > SLIP_THRESHOLD and not self._slipping:
            self._slipping = True
            self._hazard(
                "track_slip",
                t,
                f"belts slid {slid:.1f} in over the stairs in {travel:.1f} in of belt travel"
                f" ({t - t0:.1f} s)",
            )
        elif slip < SLIP_THRESHOLD / 2:
            self._slipping = False

    def strike_limit_n(self, pitch_rad: float) -> float:
        """The most face force the robot can press quasi-statically at this pitch: both tracks'
        drive force plus the weight's horizontal share on a slope, W sin(pitch) cos(pitch)."""
        drive = _STRIKE_DRIVE_SIDES * self.profile.track_drive_force_n
        return drive + self._weight_n * abs(math.sin(pitch_rad) * math.cos(pitch_rad))

    def _com_outside_sideways(self, support: np.ndarray, com: np.ndarray) -> bool:
        """The centre of mass outside the support polygon across the robot: its horizontal offset
        along the chassis's lateral axis beyond every contact's. (Along the robot it leaves the
        polygon by design -- the nose goes over an apex or a landing edge and the flippers catch it;
        that is the protocols' business and a drop without contact is a fall.)"""
        _, r = self._chassis_frame()
        lat = np.array([r[0, 1], r[1, 1]])
        n = float(np.hypot(lat[0], lat[1]))
        if n < 1e-6:  # on its side: the roll limit has it
            return False
        lat /= n
        ys = support @ lat
        yc = float(lat @ com[:2])
        return not (float(ys.min()) <= yc <= float(ys.max()))

    # --- sensors --------------------------------------------------------------------------------------
    def _dropped(self, device: str, t: float) -> bool:
        return any(x.device == device and x.at_t <= t < x.at_t + x.duration_s for x in self._dropouts)

    def _sample(self, t: float) -> SensorFrame:
        p, noise, rng, last, d = self.profile, self.noise, self._rng, self._last, self.d
        drops = bool(self._dropouts)
        if not (drops and self._dropped("ir", t)):
            d_front, d_rear = self._ir_distance_in("ir_front"), self._ir_distance_in("ir_rear")
            af, ar = self._ir_front.sample(t, d_front), self._ir_rear.sample(t, d_rear)
            cal = p.gp2d12
            self._ir_vals = (af, ar, gp2d12_distance_in(af, cal), gp2d12_distance_in(ar, cal))
            last["ir"] = t
        if not (drops and self._dropped("dwt", t)):
            sd, cf, cr = noise.dwt_sd_v, p.dwt_front, p.dwt_rear
            phi_f = math.degrees(float(d.qpos[self._jnt["front"]]))
            phi_r = math.degrees(float(d.qpos[self._jnt["rear"]]))
            vf = dwt_volts(phi_f, cf) + (sd and sd * rng.gauss())
            vr = dwt_volts(phi_r, cr) + (sd and sd * rng.gauss())
            vf = adc_to_volts(volts_to_adc(vf, cf.vref), cf.vref)
            vr = adc_to_volts(volts_to_adc(vr, cr.vref), cr.vref)
            self._dwt_vals = (vf, vr, dwt_angle_deg(vf, cf), dwt_angle_deg(vr, cr))
            last["dwt"] = t
        # TCM2 tilt: specific force over the last tick, low-passed, in the chassis frame.
        dt = t - self._t_prev
        v = d.qvel[0:3].copy()
        if dt > 0.0:
            f = (v - self._v_prev) / dt + np.array([0.0, 0.0, G])
            self._f_lp += (f - self._f_lp) * (dt / (TILT_TAU_S + dt))
        self._v_prev, self._t_prev = v, t
        if self._compass_k / _COMPASS_HZ <= t:
            while self._compass_k / _COMPASS_HZ <= t:
                self._compass_k += 1
            if not (drops and self._dropped("compass", t)):
                _, r = self._chassis_frame()
                fb = r.T @ self._f_lp
                tilt_pitch = math.degrees(math.atan2(fb[0], fb[2]))
                tilt_roll = math.degrees(math.atan2(fb[1], fb[2]))
                true_pitch = math.degrees(self._pitch_roll_yaw()[0])
                sd = (
                    noise.compass_sd_incline_deg
                    if abs(true_pitch) > noise.compass_incline_deg
                    else noise.compass_sd_level_deg
                )
                h = (self._heading0 + self.skew_deg) + (sd and sd * rng.gauss())
                h = (round(h * 10.0) / 10.0) % 360.0
                tilt, limit = noise.tilt_sd_deg, p.inclinometer_range_deg
                # the inclinometer's range (profile, as the kinematic world): beyond it, the limit
                pitch_read = min(limit, max(-limit, tilt_pitch + (tilt and tilt * rng.gauss())))
                roll_read = min(limit, max(-limit, tilt_roll + (tilt and tilt * rng.gauss())))
                self._compass_vals = (h, round(pitch_read * 10.0) / 10.0, round(roll_read * 10.0) / 10.0)
                last["compass"] = t
        ir, dwt, comp = self._ir_vals or _NONE4, self._dwt_vals or _NONE4, self._compass_vals or _NONE4
        return SensorFrame(
            t, ir[0], ir[1], ir[2], ir[3], dwt[0], dwt[1], dwt[2], dwt[3], comp[0], comp[1], comp[2],
            t - last["ir"], t - last["dwt"], t - last["compass"],
        )  # fmt: skip


_PARTS = ("belly", "front flipper", "rear flipper", "main tracks")


def _part_of(geom: str) -> str:
    """The robot part a geom belongs to: belly, front/rear flipper pair, main tracks."""
    if geom == "belly":
        return "belly"
    return {"f": "front flipper", "r": "rear flipper"}.get(geom[:1], "main tracks")


def _asdict(o: StairOptions) -> dict:
    return {f: getattr(o, f) for f in o.__slots__}  # type: ignore[attr-defined]
