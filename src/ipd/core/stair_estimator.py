"""Where the robot is on a known flight: a grid (hidden Markov model) filter over its position (issue 12).

The thesis counts second-difference impulses (2.3.1); issue 3's counter counts turning points by
rules. Both decide from the shape of one signal. Here the flight is known (rise, run, steps from Set
Behavior) and the robot moves along it by its tracks, so every reading is *predicted* from where the
robot is, by appendix B's geometry, and the count is simply where the robot is: the number of
nosings its front beam has passed.

State, per hypothesis: the horizontal position ``s`` of the chassis centre in the travel frame (a
grid of ``cell_in``), its speed (a few speed hypotheses, ``speed_bin_in_s`` apart) and the height
``h`` of the sensors above the chassis's contact line (a Gaussian per cell: a Rao-Blackwellised
Kalman filter, since a reading is linear in ``h``).

* **Prediction**: the body's pose on the stairs is not a function of the distance alone while the
  flippers move, so the TCM2 pitch and the DWT flipper angles are inputs: each tick the chain rear
  flipper, chassis, front flipper is rested at the measured pitch on the highest supports under
  each cell (:class:`ipd.core.stair_surface.FlightGeometry`), and each GP2D12 beam is cast
  perpendicular to it (appendix B, gamma = 90 deg): a beam reads ``h + D0``, with ``D0`` the range
  from the beam's foot on the contact line to the stair. A pitch at the inclinometer's rail may be
  anything beyond it; without a reading, the protocols' pose ``ChassisPose`` (``flight_model``).
* **Motion**: each speed hypothesis moves its cells by ``v dt cos(pitch)``. With the drive hint
  (``drive_pct``, the command last written) the speeds are drawn towards the commanded speed as the
  Andros link delivers it (thesis 2.1: sampled at 5 Hz, acting 0.2 s late), with the odometry error
  of slipping tracks, and a slide down the flight (traction lost) may start at any time and lasts
  about a second; without it (``ipd stairs``) the speed wanders freely over the robot's range.
* **Measurement**: each beam's range in inches with its noise as a function of range: the GP2D12's
  output noise and the TLC545's quantisation in counts, turned into inches by the response's slope
  (0.02 in a count at 4 in, 0.27 at 15 in), plus the texture of the surface, the whole-inch rounding of
  the flight's numbers and a nosing's overhang (on riser hits) in inches, and the 0-32 ms age of a
  31.25 Hz value polled at 20 Hz times the slope of the prediction; a small uniform part for spikes.
  A reading at the ADC rail (closer than 3.5 in) or beyond the sensor's range says nothing and is
  skipped.

Counting only where a nosing can be: the count of every cell comes from the geometry, so nothing is
counted on the level before or after the flight and the count never exceeds ``steps``. Pure numpy,
seeded by nothing (it is deterministic); O(cells in the belief's support x speeds) a tick.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Literal

import numpy as np

from ipd.core.calibration import gp2d12_distance_in
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import Staircase, StairParams
from ipd.core.stair_surface import ChassisPose, FlightGeometry, beam_ray

Direction = Literal["ascend", "descend"]
Start = Literal["approach", "on_flight"]
PHASES = ("before", "on_flight", "after")
_RAY_FROM_IN = 4.0  # rays are cast from this far above the contact line (inside the chassis), then
# shortened by it: the contact line touches the nosings, so a ray from it could start on a surface
_MAX_RANGE_IN = 60.0
_TINY = 1e-6  # belief below this share of the peak is dropped from the support


@dataclass(frozen=True, slots=True)
class FlightModel:
    """Per-cell predictions along one flight, travel frame (s increases in the direction faced)."""

    s: np.ndarray  # chassis centre, horizontal, in
    cell_in: float
    d0: np.ndarray  # (2, n): front, rear beam range from the contact line to the stair, in
    riser: np.ndarray  # (2, n): 1.0 where the beam meets a riser
    slope: np.ndarray  # (2, n): d(d0)/ds
    pitch_deg: np.ndarray  # plank pitch, + nose up in the travel direction
    count: np.ndarray  # nosings the front beam has passed
    phase: np.ndarray  # 0 before the flight, 1 on it, 2 after (the whole main track off it)
    axle_in: np.ndarray  # front axle past the flight's first nosing, horizontal, in
    steps: int
    shift_in: float  # stair x = facing * s + shift_in on the whole flight (a long one is tiled)


@dataclass(frozen=True, slots=True)
class StairEstimate:
    count: int  # nosings the front beam has passed (the reported count, with hysteresis)
    confidence: float  # probability of that count
    phase: str  # "before", "on_flight", "after"
    phase_confidence: float
    flight_distance_in: float  # front axle past the flight's first nosing, horizontal (negative before)
    flight_distance_sd_in: float
    speed_in_s: float  # estimated speed along the track
    height_in: float  # estimated sensor height above the contact line


def _beams(st: Staircase, xc: float, zc: float, th: float, f: int, offsets: tuple[float, float]):
    """Each beam's range from the contact line to the stair (in) and whether it meets a riser."""
    d0, riser = [], []
    for off in offsets:
        px, pz, dx, dz = beam_ray(xc, zc, th, f * off, _RAY_FROM_IN)
        r = st.raycast(px, pz, dx, dz, _MAX_RANGE_IN)
        if not math.isfinite(r):
            r = _MAX_RANGE_IN
        u = (px + dx * r - st.x0_in) / st.run_in
        on_riser = abs(u - round(u)) * st.run_in < 1e-6 and 0 <= round(u) < st.steps
        d0.append(max(r - _RAY_FROM_IN, 0.0))
        riser.append(1.0 if on_riser else 0.0)
    return d0, riser


def _cell_row(
    st: Staircase, xc: float, zc: float, th: float, f: int, length: float, offsets: tuple[float, float]
):
    d0, riser = _beams(st, xc, zc, th, f, offsets)
    px, pz, dx, dz = beam_ray(xc, zc, th, f * offsets[0], _RAY_FROM_IN)
    count = 0
    for k in range(1, st.steps + 1):
        nx, nz = st.nosing(k)
        if f * ((nx - px) * dz - (nz - pz) * dx) > 0.0:
            count += 1
    half = length / 2 * math.cos(th)
    rear_axle, front_axle = xc - f * half, xc + f * half
    if f == 1:
        after = rear_axle > st.landing_x_in
        axle = front_axle - st.x0_in
    else:
        after = rear_axle < st.x0_in
        axle = st.landing_x_in - front_axle
    phase = 0 if count == 0 else (2 if after and count == st.steps else 1)
    return d0, riser, th, count, phase, axle


@lru_cache(maxsize=32)
def flight_model(
    rise_in: float,
    run_in: float,
    steps: int,
    direction: Direction,
    chassis_length_in: float,
    ir_front_x_in: float,
    ir_rear_x_in: float,
    approach_in: float,
    beyond_in: float,
    cell_in: float,
    flipper_length_in: float,
) -> FlightModel:
    """The predictions for one flight (cached: a Set Behavior builds it once)."""
    n_per = max(1, round(run_in / cell_in))
    cell = run_in / n_per  # a whole number of cells a step, so the flight's middle tiles exactly
    half = chassis_length_in / 2
    # A flight longer than this is built short and its middle repeated: the plank (40 in) and the
    # beams see the same thing at every step once both plank ends are a step inside the flight.
    k_build = min(steps, 2 * math.ceil(chassis_length_in / run_in) + 6)
    st = Staircase(rise_in, run_in, k_build, 0.0)
    f = 1 if direction == "ascend" else -1
    margin = half + 4.0
    if f == 1:
        x_lo, x_hi = -(approach_in + margin), st.landing_x_in + half + beyond_in
    else:
        x_lo, x_hi = -(half + beyond_in), st.landing_x_in + approach_in + margin
    i_lo, i_hi = math.floor(x_lo / cell), math.ceil(x_hi / cell)
    xs = np.arange(i_lo, i_hi + 1) * cell
    offsets = (ir_front_x_in, ir_rear_x_in)
    # The chassis pose the protocols give, cell by cell in the order the robot passes them (the
    # apex's let-down depends on the pose before): the plank on the nosings, the raised front
    # flippers meeting nosing 1 early on an ascent, the nose let down over the apex, the tip over
    # the landing edge on a descent (thesis 3.2.4-3.2.7; ``ChassisPose``).
    profile = replace(
        ANDROS,
        chassis_length_in=chassis_length_in,
        ir_front_x_in=ir_front_x_in,
        ir_sensor_offset_in=ir_front_x_in - ir_rear_x_in,
        flipper_length_in=flipper_length_in,
    )
    pose = ChassisPose(st, direction, profile)
    order = range(len(xs)) if f == 1 else range(len(xs) - 1, -1, -1)
    poses: list[tuple[float, float]] = [(0.0, 0.0)] * len(xs)
    th_prev = None
    for i in order:
        poses[i] = pose.at(float(xs[i]), th_prev)
        th_prev = poses[i][1]
    rows = [
        _cell_row(st, float(x), zc, th, f, chassis_length_in, offsets)
        for x, (zc, th) in zip(xs, poses, strict=True)
    ]
    d0 = np.array([r[0] for r in rows]).T
    riser = np.array([r[1] for r in rows]).T
    th = np.array([r[2] for r in rows])
    pitch = np.degrees(f * th)
    count = np.array([r[3] for r in rows], dtype=np.int64)
    phase = np.array([r[4] for r in rows], dtype=np.int64)
    axle = np.array([r[5] for r in rows])
    if f == -1:
        xs = -xs[::-1]
        d0, riser = d0[..., ::-1], riser[..., ::-1]
        pitch = pitch[::-1]
        count, phase, axle = count[::-1], phase[::-1], axle[::-1]
    extra = steps - k_build
    if extra > 0:
        i_a = int(np.argmax(count == k_build // 2))
        i_b = i_a + n_per
        reps = np.arange(1, extra + 1)

        def tile(a: np.ndarray, step: float = 0) -> np.ndarray:
            mid = np.concatenate([a[..., i_a:i_b] + step * r for r in reps], axis=-1)
            return np.concatenate([a[..., :i_b], mid, a[..., i_b:] + step * extra], axis=-1)

        d0, riser, pitch, phase = tile(d0), tile(riser), tile(pitch), tile(phase)
        count, axle = tile(count, 1), tile(axle, run_in)
        xs = xs[0] + np.arange(len(count)) * cell
    slope = np.gradient(d0, cell, axis=1)
    shift = float(max(extra, 0) * run_in) if f == -1 else 0.0
    return FlightModel(xs, cell, d0, riser, slope, pitch, count, phase, axle, steps, shift)


def prepare(
    profile: PlatformProfile, params: StairParams, direction: Direction, start: Start = "approach"
) -> FlightModel:
    """The flight model :meth:`StairEstimator.reset` will use for this flight, built now (cached).

    Building it takes tens of milliseconds of CPU, more than a 50 ms tick can spare, so the service
    calls this off the tick when a Set Behavior arrives (``Controller.preparation``); the tick's
    reset then finds it in the cache. The same arguments give the same model either way."""
    tu = profile.stair_estimator
    steps = params.steps + (4 if start == "on_flight" else 0)  # room to count on from the middle
    return flight_model(
        float(params.rise_in),
        float(params.run_in),
        int(steps),
        direction,
        profile.chassis_length_in,
        profile.ir_front_x_in,
        profile.ir_rear_x_in,
        tu.approach_in,
        tu.beyond_in,
        tu.cell_in,
        profile.flipper_length_in,
    )


class StairEstimator:
    """The grid filter; ``reset`` with the flight, then ``update`` once a tick."""

    def __init__(self, profile: PlatformProfile = ANDROS) -> None:
        self.profile = profile
        self.tuning = tu = profile.stair_estimator
        v_lo = -(tu.slide_speed_in_s + 2.0)
        v_hi = max(1.3 * profile.max_speed_in_s, tu.slide_speed_in_s + 2.0)  # issue 3: speed +-30 %
        self.speeds = np.arange(v_lo, v_hi + tu.speed_bin_in_s / 2, tu.speed_bin_in_s)
        cal = profile.gp2d12
        # A count at either rail says nothing of the distance (closer than 3.5 in, or nothing seen).
        self._adc_ok = (cal.adc_min + 1, cal.adc_max - 1)
        self._far_in = 1.25 * cal.range_max_in
        self._span_in = cal.range_max_in - gp2d12_distance_in(cal.adc_max, cal)
        self._cal = cal
        self._offsets = np.array([[profile.ir_front_x_in], [profile.ir_rear_x_in]])  # (beam, 1), in
        self.model: FlightModel | None = None
        self.estimate: StairEstimate | None = None

    # ------------------------------------------------------------------------------------ reset
    def reset(self, params: StairParams, direction: Direction, start: Start = "approach") -> None:
        """A new flight. ``start``: "approach" (ascent: on the floor facing riser 1; descent: on the
        landing facing its edge, the front axle within ``approach_in``), or "on_flight" (somewhere on
        the flight, the place within a step unknown: counts are then relative to the start)."""
        p, tu = self.profile, self.tuning
        steps = params.steps + (4 if start == "on_flight" else 0)  # room to count on from the middle
        m = prepare(p, params, direction, start)
        self.model, self.direction = m, direction
        n, nm = len(m.s), len(self.speeds)
        if start == "approach":
            prior = (m.axle_in >= -tu.approach_in) & (m.axle_in <= 0.0) & (m.count == 0)
            self.base = 0
        else:
            interior = m.phase == 1
            k = int(m.count[interior].min()) + 2
            prior = m.count == k
            self.base = k
        self.W = np.zeros((nm, n))
        self.W[:, prior] = 1.0
        self.W /= self.W.sum()
        idx = np.flatnonzero(prior)
        self.lo, self.hi = int(idx[0]), int(idx[-1]) + 1
        self.hm = np.full(n, p.ir_height_in)
        self.hv = np.full(n, tu.height_sd_in**2)
        # Each beam's measurement variance (in^2): the texture, here; where the beams are cast (they
        # depend on the pose) the sample age and the grid times the prediction's slope along the
        # flight (speed up to the profile's top speed), the rounded dimensions (their error grows
        # with the depth below the stair line) and the overhang (on riser hits).
        self._depth = params.rise_in * params.run_in / math.hypot(params.rise_in, params.run_in)
        # The steepest flight the whole-inch rise and run allow: a saturated pitch may be up to it.
        tol = tu.dimension_tol_in
        self._beta_max_deg = math.degrees(math.atan2(params.rise_in + tol, max(params.run_in - tol, tol)))
        self._pos_sd2 = (p.max_speed_in_s * tu.sample_age_s) ** 2 / 3.0 + m.cell_in**2 / 12.0
        self._r_static = tu.texture_rms_in**2
        f = 1 if direction == "ascend" else -1
        self.geom = FlightGeometry(Staircase(params.rise_in, params.run_in, steps, 0.0), f, m.shift_in, p)
        self._cnt = m.count.copy()  # nosings the front beam's foot has passed, per cell, at the pose now
        self._pitch: float | None = None  # the TCM2 pitch last read (deg, travel frame) and when
        self._pitch_t = -math.inf
        self._flippers: tuple[float | None, float | None] = (None, None)
        self._noise_c2 = tu.ir_noise_counts**2 + 1.0 / 12.0
        self._t: float | None = None
        self._cmds: deque[tuple[float, float]] = deque(maxlen=64)
        self._count = 0
        self._pitch_now = 0.0
        self._downhill = -1.0 if direction == "ascend" else 1.0
        self.estimate = None

    # ----------------------------------------------------------------------------------- update
    def update(
        self,
        t: float,
        front_adc: int | None,
        rear_adc: int | None,
        drive_pct: float | None = None,
        pitch_deg: float | None = None,
        flippers_deg: tuple[float | None, float | None] = (None, None),
    ) -> StairEstimate:
        """One tick at time ``t``: the beams' counts (``None``: no fresh reading), the drive last
        commanded in percent (+ forward; ``None``: unknown), the compass pitch (``None``: no fresh
        reading) and the flipper angles front, rear from the DWTs (``None``: unknown)."""
        if self.model is None:
            raise RuntimeError("StairEstimator.update before reset")
        dt = 0.0 if self._t is None else t - self._t
        if drive_pct is not None and self._t is not None:
            self._cmds.append((self._t, drive_pct * 0.01 * self.profile.max_speed_in_s))
        self._t = t
        if pitch_deg is not None and math.isfinite(pitch_deg):
            self._pitch, self._pitch_t = float(pitch_deg), t
        self._flippers = flippers_deg
        if dt > 0.0:
            self._predict(dt, drive_pct is not None)
        self._measure(front_adc, rear_adc)
        self.estimate = self._report()
        return self.estimate

    def _command(self, t: float) -> tuple[float, float]:
        """(mean, half-spread) of the commanded speed now in effect: the link samples the last
        command at 5 Hz and applies it 0.2 s later (thesis 2.1), so what acts now was written
        between ``lag + 1/rate`` and ``lag`` ago."""
        p = self.profile
        t1 = t - p.actuation_lag_s
        t0 = t1 - 1.0 / p.link_rate_hz
        vs = [v for tc, v in self._cmds if t0 - 1e-9 <= tc <= t1 + 1e-9]
        if not vs:
            older = [v for tc, v in self._cmds if tc < t0]
            vs = older[-1:] or [0.0]
        return sum(vs) / len(vs), (max(vs) - min(vs)) / 2.0

    def _predict(self, dt: float, hinted: bool) -> None:
        tu, v, m = self.tuning, self.speeds, self.model
        assert m is not None
        lo, hi = self.lo, self.hi
        w = self.W[:, lo:hi]
        # 1. Speed hypotheses: part of each is re-drawn from what the drive (or nothing) says.
        if hinted:
            vc, spread = self._command(self._t or 0.0)
            sd = math.sqrt((tu.slip_frac * vc) ** 2 + spread**2 + (tu.speed_bin_in_s / 2) ** 2)
            a_cmd = 1.0 - math.exp(-dt / tu.command_tau_s)
            p_slide = min(0.5, tu.slide_rate_per_s * dt / a_cmd)
            g = self._downhill
            q = (1.0 - p_slide) * np.exp(-0.5 * ((v - vc) / sd) ** 2)
            q += p_slide * np.exp(-0.5 * ((v - g * tu.slide_speed_in_s) / tu.speed_bin_in_s) ** 2)
            sliding = (np.abs(v - vc) > 3.0 * sd + tu.speed_bin_in_s) & (g * v > 0.0)
            alpha = np.where(sliding, 1.0 - math.exp(-dt / tu.slide_tau_s), a_cmd)
        else:
            q = np.ones_like(v)
            alpha = np.full_like(v, 1.0 - math.exp(-dt / tu.free_tau_s))
        q /= q.sum()
        pool = alpha @ w
        w = (1.0 - alpha)[:, None] * w + q[:, None] * pool[None, :]
        # 2. Each speed moves its cells (linear interpolation between whole-cell shifts).
        pitch = self._pitch if self._pitch_fresh() else self._pitch_now
        shift = v * dt * math.cos(math.radians(pitch)) / m.cell_in
        k = np.floor(shift).astype(np.int64)
        frac = shift - k
        kmin, kmax = int(k.min()), int(k.max()) + 1
        n = len(m.s)
        nlo, nhi = max(0, lo + kmin), min(n, hi + kmax)
        pad = kmax - kmin + 2
        hm, hv = self.hm[lo:hi], self.hv[lo:hi]
        x = np.zeros((3, len(v), hi - lo + 2 * pad))
        x[0, :, pad:-pad] = w
        x[1, :, pad:-pad] = w * hm
        x[2, :, pad:-pad] = w * (hv + hm * hm)
        # Each speed row's cells, read shifted by its whole cells and the fraction (one gather).
        idx = (nlo - lo + pad - k)[:, None] + np.arange(nhi - nlo)[None, :]
        src = np.take_along_axis(x, idx[None], axis=2)
        src1 = np.take_along_axis(x, idx[None] - 1, axis=2)
        out = src + frac[None, :, None] * (src1 - src)
        self.W[:, lo:hi] = 0.0
        self.W[:, nlo:nhi] = out[0]
        wc = out[0].sum(axis=0)
        ok = wc > 0.0
        safe = np.where(ok, wc, 1.0)
        mean = np.where(ok, out[1].sum(axis=0) / safe, self.profile.ir_height_in)
        var = np.where(ok, out[2].sum(axis=0) / safe - mean * mean, tu.height_sd_in**2)
        self.hm[nlo:nhi] = mean
        self.hv[nlo:nhi] = np.maximum(var, 0.0) + (tu.height_rate_in_s * dt) ** 2
        self.lo, self.hi = nlo, nhi

    def _pitch_fresh(self) -> bool:
        return self._t is not None and self._t - self._pitch_t <= self.tuning.pitch_hold_s

    def _pose_pitches(self, lo: int, hi: int) -> list[np.ndarray]:
        """The chassis pitches (rad, travel frame) each cell may be at, as equally likely
        alternatives: the TCM2's reading, which the flippers and the supports make whatever it is (a
        known input, not a prediction). A reading at the inclinometer's rail (within its
        resolution) is either that pitch or anything beyond it: the flight's own pose there (never
        below the rail) and a grid of pitches up to the steepest flight the numbers allow. Without a
        reading, the flight's pose."""
        m, tu = self.model, self.tuning
        assert m is not None
        plank = m.pitch_deg[lo:hi]
        if not self._pitch_fresh() or self._pitch is None:
            return [np.radians(plank)]
        z, lim = self._pitch, tu.inclinometer_limit_deg
        reading = np.full(hi - lo, math.radians(z))
        # A saturated TCM2 reads its rail; a reading off the rail (beyond it too: that instrument
        # does not saturate there) is the pitch.
        if abs(abs(z) - lim) > tu.pitch_resolution_deg:
            return [reading]
        sign = 1.0 if z > 0 else -1.0
        # Beyond the rail the body may be at any pitch up to the steepest flight the whole-inch
        # numbers allow (the real flight may be steeper than the nominal one, and while the body
        # pitches onto it or over the edge the world's chain is not the flight's pose either), so
        # pitches every ``pitch_step_deg`` from the rail to that stand beside the flight's own pose.
        span = max(self._beta_max_deg - abs(z), 0.0)
        n = math.ceil(span / tu.pitch_step_deg - 1e-9)
        grid = np.radians(sign * (abs(z) + span * np.arange(1, n + 1) / max(n, 1)))
        beyond = np.broadcast_to(grid[:, None], (n, hi - lo))  # rows of one view: no array a pitch
        return [reading, np.radians(sign * np.maximum(sign * plank, abs(z))), *beyond]

    def _beams_like(
        self,
        s: np.ndarray,
        th: np.ndarray,
        hm: np.ndarray,
        hv: np.ndarray,
        adcs: tuple[int | None, int | None],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(likelihood, height mean, height variance, front beam foot) of each (alternative, cell):
        all arguments are ``(alternatives, cells)`` arrays, cast in one array op (the tick's cost is
        numpy's per-call overhead, so the alternatives share one call)."""
        m, tu, g = self.model, self.tuning, self.geom
        assert m is not None
        shape = th.shape
        zs = [(i, gp2d12_distance_in(a, self._cal)) for i, a in enumerate(adcs) if self._usable(a)]
        zs = [(i, z) for i, z in zs if z <= self._far_in]
        if not zs:  # nothing to weigh by: only where the front beam's foot is (the count)
            return np.ones(shape), hm, hv, g.beam_foot(s, th, self._offsets[0, 0])
        s, th = s.ravel(), th.ravel()
        zc = g.rest_z(s, th, *self._flippers)
        eps = tu.spike_prob
        # Both beams in one cast (row 0 front, row 1 rear).
        r2, riser2, foot2 = g.beams(s, zc, th, self._offsets, _RAY_FROM_IN, _MAX_RANGE_IN)
        foot = foot2[0].reshape(shape)
        # (beam, alternative, cell) from here on.
        d0 = np.maximum(r2 - _RAY_FROM_IN, 0.0).reshape((2, *shape))
        riser2 = riser2.reshape((2, *shape))
        # The prediction's slope along the flight (cells are contiguous): the steeper side of each.
        slope = np.zeros_like(d0)
        if shape[-1] > 1:
            ds = np.abs(np.diff(d0, axis=-1)) * (1.0 / m.cell_in)
            slope[..., 1:] = ds
            slope[..., :-1] = np.maximum(slope[..., :-1], ds)
        r_pose = (
            (tu.dimension_tol_in * np.minimum(d0 / self._depth, 1.5)) ** 2
            + (tu.overhang_tol_in * riser2) ** 2
            + slope**2 * self._pos_sd2
            + self._r_static
        )
        like = None
        for i, z in zs:
            pred = d0[i] + hm
            d = np.maximum(pred, 1.0)
            dd_dc = 0.9 * d * (d / self._cal.scale) ** (1.0 / 0.9)  # |d distance / d count|
            var = hv + self._noise_c2 * dd_dc**2 + r_pose[i]
            innov = z - pred
            gk = (1.0 - eps) * np.exp(-0.5 * innov * innov / var) / np.sqrt(2.0 * math.pi * var)
            lik = gk + eps / self._span_in
            gain = (gk / lik) * hv / var
            hm = hm + gain * innov
            hv = hv * (1.0 - gain)
            like = lik if like is None else like * lik
        return like, hm, hv, foot

    def _usable(self, adc: int | None) -> bool:
        """A count at either ADC rail (closer than 3.5 in, or nothing seen) says nothing."""
        return adc is not None and self._adc_ok[0] <= adc <= self._adc_ok[1]

    def _measure(self, front_adc: int | None, rear_adc: int | None) -> None:
        """Weight each cell by how well it predicts the readings; update its riding height.

        Each beam is cast from the cell's chassis pose: the measured pitch, the contact line's height
        from the supports under the body at that pitch with the measured flipper angles
        (``FlightGeometry.rest_z``, the world's own physics), so the flippers' part in the pose is
        measured, never assumed. Alternative pitches (a reading at the rail) are merged by moments.
        """
        m = self.model
        assert m is not None
        lo, hi = self.lo, self.hi
        ths = np.stack(self._pose_pitches(lo, hi))  # (alternatives, cells)
        n_alt = len(ths)
        s = np.broadcast_to(m.s[lo:hi], ths.shape)
        hm0 = np.broadcast_to(self.hm[lo:hi], ths.shape)
        hv0 = np.broadcast_to(self.hv[lo:hi], ths.shape)
        ls, hms, hvs, feet = self._beams_like(s, ths, hm0, hv0, (front_adc, rear_adc))
        if n_alt == 1:
            like, hm, hv, foot = ls[0], hms[0], hvs[0], feet[0]
        else:
            like = ls.mean(axis=0)
            rho = ls / np.where(like > 0.0, like * n_alt, 1.0)[None, :]
            hm = (rho * hms).sum(axis=0)
            hv = (rho * (hvs + (hms - hm[None, :]) ** 2)).sum(axis=0)
            foot = feet[np.argmax(ls, axis=0), np.arange(hi - lo)]
        self._cnt[lo:hi] = self.geom.nosings_passed(foot)
        w = self.W[:, lo:hi] * like[None, :]
        total = float(w.sum())
        if not total > 0.0 or not math.isfinite(total):
            return  # nothing explains the readings: keep the prediction (never crash)
        w /= total
        self.hm[lo:hi] = hm
        self.hv[lo:hi] = hv
        self.W[:, lo:hi] = w
        wc = w.sum(axis=0)
        keep = np.flatnonzero(wc > _TINY * wc.max())
        nlo, nhi = lo + int(keep[0]), lo + int(keep[-1]) + 1
        self.W[:, lo:nlo] = 0.0
        self.W[:, nhi:hi] = 0.0
        self.lo, self.hi = nlo, nhi

    def _report(self) -> StairEstimate:
        m, tu = self.model, self.tuning
        assert m is not None
        lo, hi = self.lo, self.hi
        w = self.W[:, lo:hi]
        wc = w.sum(axis=0)
        wc = wc / wc.sum()
        counts = self._cnt[lo:hi]
        c0 = int(counts.min())
        pk = np.bincount(counts - c0, weights=wc)
        best = int(np.argmax(pk))
        cur = self._count + self.base - c0
        p_cur = float(pk[cur]) if 0 <= cur < len(pk) else 0.0
        if best != cur and pk[best] >= tu.switch_prob:
            cur, p_cur = best, float(pk[best])
            self._count = best + c0 - self.base
        ph = np.bincount(m.phase[lo:hi], weights=wc, minlength=3)
        phase = int(np.argmax(ph))
        axle = m.axle_in[lo:hi]
        mean = float(wc @ axle)
        sd = math.sqrt(max(float(wc @ (axle - mean) ** 2), 0.0))
        self._pitch_now = float(wc @ m.pitch_deg[lo:hi])
        return StairEstimate(
            count=self._count,
            confidence=p_cur,
            phase=PHASES[phase],
            phase_confidence=float(ph[phase]),
            flight_distance_in=mean,
            flight_distance_sd_in=sd,
            speed_in_s=float(w.sum(axis=1) @ self.speeds),
            height_in=float(wc @ self.hm[lo:hi]),
        )
