"""``SimulatedRobot``: a robot on a staircase behind the ``Hardware`` interface (issue 4).

The tick loop drives it like the real drivers: ``read(t)`` advances the physics on the virtual clock
to ``t`` and samples every sensor into a ``SensorFrame``; ``write(cmd, t)`` hands a command to the
simulated Andros link (5 Hz, 0.2 s late). ``truth`` is the ground truth beside it, for tests and
summaries only, never for the controller. Physics and hazard rules: docs/simulator.md.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ipd.core.calibration import adc_to_volts, dwt_angle_deg, dwt_volts, gp2d12_distance_in, volts_to_adc
from ipd.core.frames import NEVER, ActuatorCommand, SensorFrame
from ipd.core.ir_model import GP2D12Model
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import Staircase, StairParams
from ipd.core.stair_surface import StairSurface, SurfaceSpec
from ipd.hardware.sim.body import BodyPose, StairTerrain
from ipd.hardware.sim.link import ActuationLink
from ipd.hardware.sim.noise import Disturbance, LinearSlip, SensorDropout, SimNoise, YawSlip

TIP_OVER_SKEW_DEG = 25.0  # thesis 3.2.5: beyond 25 deg the skew is unrecoverable
_IR_MAX_RANGE_IN = 40.0  # beyond the GP2D12's 80 cm; the model reads "nothing in range" past it
_COMPASS_HZ = 20.0  # thesis 2.3.3
_NONE4 = (None, None, None, None)


@dataclass(frozen=True, slots=True)
class Hazard:
    """A broken rule of docs/simulator.md: ``kind`` is one of ``flippers_not_raised``, ``nose_drop``,
    ``tip_over_risk``, ``flipper_stop_fault``; ``detail`` says where and how much."""

    kind: str
    t: float
    detail: str


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """The true state at the last ``read``/``write`` time; never shown to the controller.

    ``x_in``/``z_in``: the centre of the main-track contact line in the stair frame (x along the flight
    axis from riser 1, z up from the floor). ``pitch_deg``: chassis pitch, + nose up in the direction
    of travel. ``nosings_passed``: nosings the front axle has passed in the direction the robot faced
    at the start (an ascent counts nosing 1 first, a descent the landing edge first); a slide back
    takes them off again. ``ir_nosings_passed``: the same for the front IR beam's foot on the
    stair, which is what a stair counter can see. ``on_landing``/``on_floor``: both axles over the
    landing / the floor. ``left_stairs``: the run ended where it should, the whole body, flipper tips
    included, clear of the flight and level: on the landing after an ascent, on the floor after a
    descent. ``skew_deg``: heading - stair heading, wrapped to (-180, 180].
    ``distance_travelled_in``: track odometry, |commanded motion| integrated.
    """

    t: float
    x_in: float
    z_in: float
    pitch_deg: float
    heading_deg: float
    front_flipper_deg: float
    rear_flipper_deg: float
    nosings_passed: int
    ir_nosings_passed: int
    on_landing: bool
    on_floor: bool
    left_stairs: bool
    hazards: tuple[Hazard, ...]
    skew_deg: float
    distance_travelled_in: float
    front_axle_x_in: float
    rear_axle_x_in: float


class ScalarRng:
    """The few ``numpy.random.Generator`` methods ``GP2D12Model`` calls, on ``random.Random``.

    numpy's per-call overhead on scalars is ~1 us; this is ~0.2 us, which is most of the difference
    between 13,000 and 20,000+ simulated ticks a second. Seeded, so just as deterministic.
    """

    __slots__ = ("_r", "random", "standard_normal", "uniform")

    def __init__(self, seed: int) -> None:
        self._r = random.Random(seed)
        self.uniform = self._r.uniform
        self.random = self._r.random
        self.standard_normal = self._r.gauss

    def integers(self, low: int, high: int) -> int:
        return self._r.randrange(low, high)


def _wrap180(a: float) -> float:
    a = math.fmod(a + 180.0, 360.0)
    if a <= 0.0:
        a += 360.0
    return a - 180.0


class SimulatedRobot:
    """An Andros on a straight flight, physics on the virtual clock, sensors seeded.

    ``start_offset_in``: ascent, horizontal distance of the front axle (front of the main tracks)
    before riser 1; descent, distance of the front axle back from the landing edge, facing it.
    """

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
        surface: SurfaceSpec | None = None,
    ) -> None:
        if direction not in ("ascend", "descend"):
            raise ValueError(f"direction must be 'ascend' or 'descend', not {direction!r}")
        self.params = params
        self.direction = direction
        self.profile = profile
        self.noise = noise if noise is not None else SimNoise()
        self.stair = Staircase.from_params(params, x0_in=0.0)
        # What the beams see (issue 12: texture, nosing overhang and rounding; ideal by default).
        # The body still rests on the ideal profile: an overhang moves the nosings by ~1 in.
        self.surface = StairSurface(self.stair, surface)
        self.facing = 1 if direction == "ascend" else -1
        self.terrain = StairTerrain(self.stair, self.facing)
        self.body = BodyPose(self.terrain, profile)
        self.link = ActuationLink(profile.link_rate_hz, profile.actuation_lag_s)
        half = profile.chassis_length_in / 2.0
        self._half = half
        # The front axle's travel coordinate; the centre sits half a chassis behind it, horizontally.
        front_s = -start_offset_in if self.facing == 1 else -(self.stair.landing_x_in + start_offset_in)
        self._heading = float(params.heading_deg if start_heading_deg is None else start_heading_deg) % 360.0
        self._phi_f = min(max(start_front_flipper_deg, profile.flipper_min_deg), profile.flipper_max_deg)
        self._phi_r = min(max(start_rear_flipper_deg, profile.flipper_min_deg), profile.flipper_max_deg)
        self._theta = 0.0
        for _ in range(8):  # the start pose may be on the flight: find the pitch and centre together
            self._s = front_s - half * math.cos(self._theta)
            self._theta, self._zc = self.body.rest(self._s, self._theta, self._phi_f, self._phi_r)
        self._rested = (self._s, self._phi_f, self._phi_r)
        self._truth: GroundTruth | None = None
        self._t = 0.0
        self._started = False
        self._odometer = 0.0
        # Seeded randomness: one numpy stream per IR sensor (GP2D12Model), one for the rest.
        ss = np.random.SeedSequence(seed)
        s_front, s_rear, s_misc = (int(c.generate_state(1)[0]) for c in ss.spawn(3))
        ir_noise = self.noise.ir()
        self._ir_front = GP2D12Model(profile.gp2d12, ir_noise, ScalarRng(s_front))  # type: ignore[arg-type]
        self._ir_rear = GP2D12Model(profile.gp2d12, ir_noise, ScalarRng(s_rear))  # type: ignore[arg-type]
        self._rng = random.Random(s_misc)
        # Disturbances.
        self._yaw = [d for d in disturbances if isinstance(d, YawSlip)]
        self._slips = [d for d in disturbances if isinstance(d, LinearSlip)]
        self._dropouts = [d for d in disturbances if isinstance(d, SensorDropout)]
        for d in (*self._yaw, *self._slips):
            if (d.at_t is None) == (d.at_step is None):
                raise ValueError(f"{d!r}: give exactly one of at_t, at_step")
        self._slip_left = 0.0  # inches still to slide
        self._slip_speed = 0.0
        # Hazard bookkeeping.
        self._hazards: list[Hazard] = []
        self._step1_checked = self.facing != 1
        self._tipping = False
        self._at_stop = {"front": False, "rear": False}
        self._nose_drop_deg = params.pitch_deg / 2.0
        # Last sensor values (held through dropouts).
        self._last: dict[str, float] = {"ir": -NEVER, "dwt": -NEVER, "compass": -NEVER}
        self._ir_vals: tuple[int, int, float, float] | None = None
        self._dwt_vals: tuple[float, float, float, float] | None = None
        self._compass_vals: tuple[float, float, float] | None = None
        self._compass_k = 0

    # --- the Hardware interface -------------------------------------------------------------------
    def read(self, t: float) -> SensorFrame:
        self._advance(t)
        return self._sample(t)

    def write(self, command: ActuatorCommand, t: float) -> None:
        self._advance(t)
        self.link.latest = command.clamped()

    def close(self) -> None:
        """Nothing to release: the world is in memory."""

    # --- ground truth -------------------------------------------------------------------------------
    @property
    def truth(self) -> GroundTruth:
        if self._truth is None:
            self._truth = self._make_truth()
        return self._truth

    def _make_truth(self) -> GroundTruth:
        pts = self.body.points(self._theta, self._phi_f, self._phi_r)
        f, sc = self.facing, self._s
        ra_x, fa_x = f * (sc + pts[1][0]), f * (sc + pts[2][0])
        xs = [f * (sc + p[0]) for p in pts]
        st = self.stair
        on_landing = min(ra_x, fa_x) >= st.landing_x_in
        on_floor = max(ra_x, fa_x) < st.x0_in
        level = abs(self._theta) < math.radians(1.0)
        clear = min(xs) > st.landing_x_in if self.facing == 1 else max(xs) < st.x0_in
        left = level and clear
        return GroundTruth(
            t=self._t,
            x_in=f * sc,
            z_in=self._zc,
            pitch_deg=math.degrees(self._theta),
            heading_deg=self._heading,
            front_flipper_deg=self._phi_f,
            rear_flipper_deg=self._phi_r,
            nosings_passed=self.terrain.nosings_behind(sc + pts[2][0]),
            ir_nosings_passed=self.terrain.nosings_behind(self._ir_foot_s()),
            on_landing=on_landing,
            on_floor=on_floor,
            left_stairs=left,
            hazards=tuple(self._hazards),
            skew_deg=self.skew_deg,
            distance_travelled_in=self._odometer,
            front_axle_x_in=fa_x,
            rear_axle_x_in=ra_x,
        )

    @property
    def skew_deg(self) -> float:
        return _wrap180(self._heading - self.params.heading_deg)

    @property
    def hazards(self) -> tuple[Hazard, ...]:
        return tuple(self._hazards)

    def pose_points(self) -> list[tuple[float, float]]:
        """Body polyline in the stair frame (rear tip, rear axle, front axle, front tip), for plots."""
        return [
            (self.facing * (self._s + dx), self._zc + dz)
            for dx, dz in self.body.points(self._theta, self._phi_f, self._phi_r)
        ]

    def ir_beams(self) -> list[tuple[float, float, float, float]]:
        """(x, z, dx, dz, ...) of each IR sensor and its unit beam in the stair frame, for plots."""
        out = []
        for u in (self.profile.ir_front_x_in, self.profile.ir_rear_x_in):
            px, pz, dx, dz = self._ir_ray(u)
            out.append((self.facing * px, pz, self.facing * dx, dz))
        return out

    # --- physics ------------------------------------------------------------------------------------
    def _advance(self, t: float) -> None:
        if t < self._t:
            raise ValueError(f"time went back: {t} < {self._t}")
        if not self._started:
            self._started = True
            self._t = t
            self.link.start_at(t)
            self._trigger_time_disturbances(t)
            self._hazard_checks(self._theta)
            return
        if t == self._t:
            return
        self._truth = None
        link = self.link
        while True:
            ts = link.next_sample_t()
            te = link.next_effect_t()
            tslip = self._t + self._slip_left / self._slip_speed if self._slip_left > 0.0 else math.inf
            tn = min(te, tslip)
            if ts < t and ts <= tn:
                self._integrate(max(ts, self._t))
                link.take_sample()
                continue
            if tn <= t:
                self._integrate(tn)
                if tn == te:
                    link.apply_due()
                continue
            break
        self._integrate(t)
        self._check_step1()
        theta_before = self._theta
        key = (self._s, self._phi_f, self._phi_r)
        if key != self._rested:  # nothing moved: the pose stands
            self._theta, self._zc = self.body.rest(self._s, self._theta, self._phi_f, self._phi_r)
            self._rested = key
        self._trigger_time_disturbances(t)
        self._trigger_step_disturbances()
        self._hazard_checks(theta_before)

    def _integrate(self, t1: float) -> None:
        """Move from the current time to ``t1`` under the effective command (kinematic: no inertia)."""
        dt = t1 - self._t
        if dt <= 0.0:
            self._t = max(self._t, t1)
            return
        p, cmd = self.profile, self.link.effective
        if cmd.rotational_z_pct:
            self._heading = (self._heading + cmd.rotational_z_pct * 0.01 * p.max_turn_rate_deg_s * dt) % 360.0
        v = cmd.linear_x_pct * 0.01 * p.max_speed_in_s
        self._odometer += abs(v) * dt
        if self._slip_left > 0.0:
            # A slip is lost traction: the tracks turn (odometry counts) but do not move the robot.
            slide = min(self._slip_left, self._slip_speed * dt)
            self._slip_left -= slide
            if self._slip_left < 1e-9:
                self._slip_left = 0.0
            ds = -self.facing * slide  # down the flight: -x in the stair frame
        else:
            ds = v * math.cos(self._theta) * math.cos(math.radians(self.skew_deg)) * dt
        self._s += ds
        if cmd.front_track_pct:
            self._phi_f = self._move_flipper("front", self._phi_f, cmd.front_track_pct, dt, t1)
        if cmd.rear_track_pct:
            self._phi_r = self._move_flipper("rear", self._phi_r, cmd.rear_track_pct, dt, t1)
        self._t = t1

    def _move_flipper(self, which: str, phi: float, pct: float, dt: float, t: float) -> float:
        p = self.profile
        phi += pct * 0.01 * p.flipper_rate_deg_s * dt
        stop = None
        if phi >= p.flipper_max_deg:
            phi, stop = p.flipper_max_deg, "top"
        elif phi <= p.flipper_min_deg:
            phi, stop = p.flipper_min_deg, "bottom"
        if stop is None:
            self._at_stop[which] = False
        elif not self._at_stop[which]:
            self._at_stop[which] = True
            self._hazard(
                "flipper_stop_fault", t, f"{which} flipper driven into its {stop} stop ({phi:+.0f} deg)"
            )
        return phi

    # --- disturbances -------------------------------------------------------------------------------
    def _trigger_time_disturbances(self, t: float) -> None:
        for d in [d for d in self._yaw if d.at_t is not None and d.at_t <= t]:
            self._yaw.remove(d)
            self._heading = (self._heading + d.deg) % 360.0
        for d in [d for d in self._slips if d.at_t is not None and d.at_t <= t]:
            self._slips.remove(d)
            self._start_slip(d)

    def _trigger_step_disturbances(self) -> None:
        if not (self._yaw or self._slips):
            return
        pts = self.body.points(self._theta, self._phi_f, self._phi_r)
        k = self.terrain.nosings_behind(self._s + pts[2][0])
        for d in [d for d in self._yaw if d.at_step is not None and k >= d.at_step]:
            self._yaw.remove(d)
            self._heading = (self._heading + d.deg) % 360.0
        for d in [d for d in self._slips if d.at_step is not None and k >= d.at_step]:
            self._slips.remove(d)
            self._start_slip(d)

    def _start_slip(self, d: LinearSlip) -> None:
        self._slip_left += d.steps * self.params.run_in
        self._slip_speed = d.speed_in_s

    # --- hazards ------------------------------------------------------------------------------------
    def _hazard(self, kind: str, t: float, detail: str) -> None:
        self._hazards.append(Hazard(kind, t, detail))
        self._truth = None

    def _check_step1(self) -> None:
        """Rule 1: climbing onto step 1 needs the front flippers raised. Checked in the pose of the
        previous tick moved forward, before the body settles: when the foremost point of the tracks
        reaches the plane of riser 1 it must be above nosing 1, or the track butts into the riser."""
        if self._step1_checked:
            return
        t = self._t
        pts = self.body.points(self._theta, self._phi_f, self._phi_r)
        fore_x, fore_z = max(pts[2:], key=lambda q: q[0])
        if self._s + fore_x >= self.stair.x0_in:
            self._step1_checked = True
            z = self._zc + fore_z
            if z < self.stair.rise_in:
                self._hazard(
                    "flippers_not_raised",
                    t,
                    f"tracks met riser 1 at {z:.1f} in, below its nosing at {self.stair.rise_in:.1f} in "
                    f"(front flipper {self._phi_f:+.0f} deg)",
                )

    def _hazard_checks(self, theta_before: float) -> None:
        t = self._t
        # 2. Nose drop: a support vanished under the nose and the pitch fell by more than beta/2 at once.
        drop = math.degrees(theta_before - self._theta)
        if drop > self._nose_drop_deg:
            where = "apex" if self.facing == 1 else "landing edge"
            self._hazard(
                "nose_drop",
                t,
                f"pitch fell {drop:.1f} deg in one tick near the {where} "
                f"(front flipper {self._phi_f:+.0f} deg)",
            )
        # 3. Skew over 25 deg on the stairs: tip-over risk (thesis 3.2.5).
        hx = self._half * math.cos(self._theta)
        ra_x, fa_x = self.facing * (self._s - hx), self.facing * (self._s + hx)
        st = self.stair
        on_stairs = not (min(ra_x, fa_x) >= st.landing_x_in or max(ra_x, fa_x) < st.x0_in)
        tipping = on_stairs and abs(self.skew_deg) > TIP_OVER_SKEW_DEG
        if tipping and not self._tipping:
            self._hazard("tip_over_risk", t, f"skew {self.skew_deg:+.1f} deg on the stairs")
        self._tipping = tipping

    # --- sensors ------------------------------------------------------------------------------------
    def _ir_ray(self, u: float) -> tuple[float, float, float, float]:
        """Sensor position and beam (travel frame): ``u`` along the chassis from C, at the mounting
        height above the contact line, beam perpendicular to the chassis towards the ground."""
        c, s = math.cos(self._theta), math.sin(self._theta)
        w = self.profile.ir_height_in
        return self._s + u * c - w * s, self._zc + u * s + w * c, s, -c

    def _ir_distance(self, u: float) -> float:
        """What the GP2D12 at ``u`` sees: its beam cast on the stairs' surface (stair frame), in inches."""
        px, pz, dx, dz = self._ir_ray(u)
        f = self.facing
        return self.surface.raycast(f * px, pz, f * dx, dz, _IR_MAX_RANGE_IN)

    def _ir_foot_s(self) -> float:
        px, _, dx, _ = self._ir_ray(self.profile.ir_front_x_in)
        return px + dx * self.profile.ir_height_in

    def _dropped(self, device: str, t: float) -> bool:
        return any(d.device == device and d.at_t <= t < d.at_t + d.duration_s for d in self._dropouts)

    def _sample(self, t: float) -> SensorFrame:
        p, noise, rng, last = self.profile, self.noise, self._rng, self._last
        drops = bool(self._dropouts)
        # IR stair counter: the board polls both GP2D12s through the TLC545 every tick (thesis 2.3.1).
        if not (drops and self._dropped("ir", t)):
            d_front, d_rear = self._ir_distance(p.ir_front_x_in), self._ir_distance(p.ir_rear_x_in)
            af, ar = self._ir_front.sample(t, d_front), self._ir_rear.sample(t, d_rear)
            cal = p.gp2d12
            self._ir_vals = (af, ar, gp2d12_distance_in(af, cal), gp2d12_distance_in(ar, cal))
            last["ir"] = t
        # DWTs: flipper angle -> volts (Eq. 2-1 inverted) -> TLC545 counts -> volts -> degrees.
        if not (drops and self._dropped("dwt", t)):
            sd, cf, cr = noise.dwt_sd_v, p.dwt_front, p.dwt_rear
            vf = dwt_volts(self._phi_f, cf) + (sd and sd * rng.gauss())
            vr = dwt_volts(self._phi_r, cr) + (sd and sd * rng.gauss())
            vf = adc_to_volts(volts_to_adc(vf, cf.vref), cf.vref)
            vr = adc_to_volts(volts_to_adc(vr, cr.vref), cr.vref)
            self._dwt_vals = (vf, vr, dwt_angle_deg(vf, cf), dwt_angle_deg(vr, cr))
            last["dwt"] = t
        # TCM2 compass: its own 20 Hz; 0.1 deg resolution; heading wrapped to [0, 360).
        if self._compass_k / _COMPASS_HZ <= t:
            while self._compass_k / _COMPASS_HZ <= t:
                self._compass_k += 1
            if not (drops and self._dropped("compass", t)):
                pitch = math.degrees(self._theta)
                if abs(pitch) > noise.compass_incline_deg:
                    sd = noise.compass_sd_incline_deg
                else:
                    sd = noise.compass_sd_level_deg
                h = self._heading + (sd and sd * rng.gauss())
                h = (round(h * 10.0) / 10.0) % 360.0
                tilt, limit = noise.tilt_sd_deg, p.inclinometer_range_deg
                # the inclinometer's range (profile): a steeper pitch reads as the limit
                pitch_read = min(limit, max(-limit, pitch + (tilt and tilt * rng.gauss())))
                self._compass_vals = (
                    h,
                    round(pitch_read * 10.0) / 10.0,
                    round((tilt and tilt * rng.gauss()) * 10.0) / 10.0,
                )
                last["compass"] = t
        ir, dwt, comp = self._ir_vals or _NONE4, self._dwt_vals or _NONE4, self._compass_vals or _NONE4
        return SensorFrame(
            t,
            ir[0],
            ir[1],
            ir[2],
            ir[3],
            dwt[0],
            dwt[1],
            dwt[2],
            dwt[3],
            comp[0],
            comp[1],
            comp[2],
            t - last["ir"],
            t - last["dwt"],
            t - last["compass"],
        )
