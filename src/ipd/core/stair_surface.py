"""The stair surface a GP2D12 beam meets, and the chassis resting on the stair (thesis appendix B).

One home for the beam-vs-stair geometry shared by the trace generator (``ipd.hardware.sim.tracegen``),
the kinematic world (``ipd.hardware.sim.world``) and the stair-position estimator
(``ipd.core.stair_estimator``):

* :class:`StairSurface`: the profile of a real flight, as issue 12 lists what a building adds to
  appendix B's two perpendicular lines: a **nosing overhang** (the tread projects ``overhang_in``
  past the riser face, square edged, ``nosing_thickness_in`` thick; building codes allow up to
  1.25 in), a **rounded nosing** (radius ``nosing_radius_in`` on the top front corner) and a
  **surface texture** fixed to the treads, the floor and the landing (carpet: a seeded band-limited
  height profile of ``texture_rms_in`` RMS, a function of the horizontal position, so the robot
  sees the same texture when it passes the same place again). With all three zero it is exactly
  :meth:`Staircase.raycast`.
* :func:`chassis_line`: a rigid plank of the chassis length resting on the upper convex hull of the
  nosings, the floor and the landing (on the flight: the stair line through the nosings, appendix
  B's frame).
* :func:`beam_ray`: the sensor position and its beam, perpendicular to the chassis (gamma = 90 deg,
  appendix B's choice), for a sensor ``offset`` along the chassis and ``height`` above its line.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ipd.core.profile import PlatformProfile
from ipd.core.stair_geometry import Staircase

# The texture is a sum of sinusoids whose wavelengths divide this length, so it is periodic with it
# and can be tabulated once: 64 in is longer than any tread (12 in) plus the chassis (40 in).
_TEXTURE_PERIOD_IN = 64.0
_TEXTURE_STEP_IN = 0.02  # table spacing: 1/12 of the shortest wavelength below
# Carpet pile and weave to the undulation of a floor: wavelengths 0.25-4 in.
_TEXTURE_LAMBDA_IN = (0.25, 4.0)
_TEXTURE_TERMS = 24
_ARC_SEGMENTS = 6  # a rounded nosing as 6 chords: < 2 % of the radius off the arc
# Lowered front flippers let the nose down over the apex, pivoting on the edge, this fast (per inch
# of travel): an engineering estimate of the protocols' "down to catch" (thesis 3.2.5).
PITCH_RATE_DEG_PER_IN = 2.0
Mode = Literal["flight", "ascend", "descend"]


@dataclass(frozen=True, slots=True)
class SurfaceSpec:
    """What a real flight adds to appendix B's profile (issue 12); all zero = the ideal profile."""

    texture_rms_in: float = 0.0  # carpet-like texture on treads, floor and landing, RMS height
    texture_seed: int = 0
    overhang_in: float = 0.0  # nosing projection past the riser face, square edged
    nosing_radius_in: float = 0.0  # rounding of the nosing's top front corner
    nosing_thickness_in: float = 1.0  # depth of the nosing's front face (a tread slab's thickness)

    @property
    def ideal(self) -> bool:
        return self.texture_rms_in == 0.0 and self.overhang_in == 0.0 and self.nosing_radius_in == 0.0


class Texture:
    """A seeded band-limited height profile h(x), tabulated over one period (inches)."""

    def __init__(self, rms_in: float, seed: int) -> None:
        rng = np.random.default_rng(seed)
        lo, hi = _TEXTURE_LAMBDA_IN
        # Harmonics n of the period with wavelength in [lo, hi], drawn log-uniformly in wavelength.
        n = np.unique(np.round(_TEXTURE_PERIOD_IN / np.exp(rng.uniform(math.log(lo), math.log(hi), 64))))
        n = rng.permutation(n)[:_TEXTURE_TERMS]
        phase = rng.uniform(0.0, 2.0 * math.pi, len(n))
        self.x = np.arange(0.0, _TEXTURE_PERIOD_IN + _TEXTURE_STEP_IN / 2, _TEXTURE_STEP_IN)
        z = np.sin(2.0 * math.pi * np.outer(self.x, n) / _TEXTURE_PERIOD_IN + phase).sum(axis=1)
        z *= rms_in / max(float(np.sqrt(np.mean(z[:-1] ** 2))), 1e-12)
        self.table = z.tolist()

    def __call__(self, x: float) -> float:
        u = (x % _TEXTURE_PERIOD_IN) / _TEXTURE_STEP_IN
        i = int(u)
        w = u - i
        t = self.table
        return t[i] + (t[i + 1] - t[i]) * w if i + 1 < len(t) else t[-1]


class StairSurface:
    """A flight's surface with overhang, rounding and texture; :meth:`raycast` like ``Staircase``'s.

    Riser k stays at ``stair.x0_in + (k-1) run``; the nosing edge of tread k is ``overhang_in`` in
    front of it (:meth:`nosing`). Each step's surface is a small polyline (riser, underside, nosing
    face, the arc, tread), the same for every step shifted by (run, rise); the floor and the landing
    are the half-lines either side. Texture is added to the top surfaces at the hit point.
    """

    def __init__(self, stair: Staircase, spec: SurfaceSpec | None = None) -> None:
        self.stair = stair
        self.spec = spec = spec or SurfaceSpec()
        self.texture = Texture(spec.texture_rms_in, spec.texture_seed) if spec.texture_rms_in > 0 else None
        o = max(spec.overhang_in, 0.0)
        t = min(max(spec.nosing_thickness_in, 0.0), stair.rise_in) if o > 0 else 0.0
        r = min(max(spec.nosing_radius_in, 0.0), stair.rise_in - t if t else stair.rise_in, stair.run_in / 2)
        self.overhang = o
        # One step's segments relative to riser k's foot (x_k, z_{k-1}) as (x1, z1, x2, z2, top):
        rise = stair.rise_in
        riser_top = rise - t if o > 0 else rise - r
        segs: list[tuple[float, float, float, float, bool]] = [(0.0, 0.0, 0.0, riser_top, False)]
        if o > 0:
            segs.append((0.0, rise - t, -o, rise - t, False))  # underside of the overhang
            segs.append((-o, rise - t, -o, rise - r, False))  # front face of the nosing
        if r > 0:
            cx, cz = -o + r, rise - r
            pts = [
                (cx - r * math.cos(a), cz + r * math.sin(a))
                for a in np.linspace(0.0, math.pi / 2, _ARC_SEGMENTS + 1)
            ]
            segs += [(a[0], a[1], b[0], b[1], False) for a, b in itertools.pairwise(pts)]
        self._tread_from = -o + r  # the flat top of tread k starts here, to riser k+1
        self._segs = segs

    @property
    def ideal(self) -> bool:
        return self.spec.ideal

    def nosing(self, k: int) -> tuple[float, float]:
        """The nosing edge of tread k (the square corner, before rounding)."""
        x, z = self.stair.nosing(k)
        return x - self.overhang, z

    def body_stairs(self) -> Staircase:
        """The staircase a chassis rests on: its nosings at the overhanging edges."""
        s = self.stair
        return Staircase(s.rise_in, s.run_in, s.steps, s.x0_in - self.overhang)

    def raycast(self, px: float, pz: float, dx: float, dz: float, max_range: float) -> float:
        """Distance along the unit ray (dx, dz) from (px, pz) to the first surface, or inf."""
        st = self.stair
        if self.spec.ideal:
            return st.raycast(px, pz, dx, dz, max_range)
        best, top_z = math.inf, None
        rise, run, x0, n = st.rise_in, st.run_in, st.x0_in, st.steps
        x_end = px + dx * max_range
        xa, xb = min(px, x_end), max(px, x_end)
        # Steps whose polyline can lie under the span (with the overhang reaching back).
        k_lo = min(n, max(1, math.floor((xa - x0) / run) + 1))  # beyond the last riser: the landing
        k_hi = min(n, math.floor((xb + self.overhang - x0) / run) + 1)
        for k in range(k_lo, k_hi + 1):
            bx, bz = x0 + (k - 1) * run, (k - 1) * rise
            for x1, z1, x2, z2, _top in self._segs:
                s = _ray_segment(px, pz, dx, dz, bx + x1, bz + z1, bx + x2, bz + z2)
                if s is not None and s < best:
                    best, top_z = s, None
            # Tread k's flat top, from behind the rounding to riser k+1 (the landing: to infinity).
            left = bx + self._tread_from
            right = math.inf if k == n else bx + run
            s = _ray_horizontal(px, pz, dx, dz, k * rise, left, right)
            if s is not None and s < best:
                best, top_z = s, k * rise
        # The floor, up to riser 1.
        s = _ray_horizontal(px, pz, dx, dz, 0.0, -math.inf, x0)
        if s is not None and s < best:
            best, top_z = s, 0.0
        if top_z is not None and self.texture is not None and dz < 0.0:
            # The textured top: solve pz + dz s = top_z + h(px + dx s) by fixed-point iteration
            # (converges: the texture's slope x tan(beam tilt) is well below 1).
            tex = self.texture
            for _ in range(3):
                best = (top_z + tex(px + dx * best) - pz) / dz
        return best if 0.0 <= best <= max_range else math.inf


def _ray_segment(
    px: float, pz: float, dx: float, dz: float, x1: float, z1: float, x2: float, z2: float
) -> float | None:
    ex, ez = x2 - x1, z2 - z1
    den = dx * ez - dz * ex
    if den == 0.0:
        return None
    wx, wz = x1 - px, z1 - pz
    s = (wx * ez - wz * ex) / den
    u = (wx * dz - wz * dx) / den
    return s if s >= 0.0 and 0.0 <= u <= 1.0 else None


def _ray_horizontal(
    px: float, pz: float, dx: float, dz: float, z: float, left: float, right: float
) -> float | None:
    if dz == 0.0:
        return None
    s = (z - pz) / dz
    if s < 0.0:
        return None
    x = px + dx * s
    return s if left <= x <= right else None


def upper_hull(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    hull: list[tuple[float, float]] = []
    for p in points:
        while len(hull) >= 2:
            (x1, z1), (x2, z2) = hull[-2], hull[-1]
            if (x2 - x1) * (p[1] - z1) - (z2 - z1) * (p[0] - x1) >= 0:  # not a right turn
                hull.pop()
            else:
                break
        hull.append(p)
    return hull


def support_edge(stairs: Staircase, xc: float, length: float) -> tuple[tuple[float, float], ...]:
    """The hull edge under ``xc`` (two support points) of a plank spanning ``length`` horizontally."""
    xl, xr = xc - length / 2, xc + length / 2
    pts = [(xl, stairs.height(xl))]
    run, x0 = stairs.run_in, stairs.x0_in
    k_lo = max(1, math.floor((xl - x0) / run) + 1)
    k_hi = min(stairs.steps, math.ceil((xr - x0) / run) + 1)
    for k in range(k_lo, k_hi + 1):
        x = x0 + (k - 1) * run
        if xl < x < xr:
            pts += [(x, (k - 1) * stairs.rise_in), (x, k * stairs.rise_in)]
    pts.append((xr, stairs.height(xr)))
    hull = upper_hull(pts)
    for a, b in itertools.pairwise(hull):
        if a[0] <= xc <= b[0] and b[0] > a[0]:
            return a, b
    return (xl, stairs.height(xc)), (xr, stairs.height(xc))  # pragma: no cover


def chassis_line(stairs: Staircase, xc: float, length: float) -> tuple[float, float]:
    """(z at xc, pitch rad) of a plank of ``length`` centred over ``xc`` resting on the profile."""
    (x1, z1), (x2, z2) = support_edge(stairs, xc, length)
    slope = (z2 - z1) / (x2 - x1)
    return z1 + slope * (xc - x1), math.atan(slope)


def plank_at_pitch(stairs: Staircase, xc: float, th: float, length: float) -> float:
    """z at ``xc`` of a plank of ``length`` (along itself) held at pitch ``th`` and lowered onto the
    profile: it rests on the highest of the nosings under it and the surface under its two ends.
    (The flippers can hold the body at other pitches than the hull's, thesis 3.2.4-3.2.7.)"""
    c, t = math.cos(th), math.tan(th)
    xl, xr = xc - length / 2 * c, xc + length / 2 * c
    z = max(stairs.height(xl) - t * (xl - xc), stairs.height(xr) - t * (xr - xc))
    run, x0 = stairs.run_in, stairs.x0_in
    for k in range(
        max(1, math.floor((xl - x0) / run) + 1), min(stairs.steps, math.ceil((xr - x0) / run) + 1) + 1
    ):
        x = x0 + (k - 1) * run
        if xl < x < xr:
            z = max(z, k * stairs.rise_in - t * (x - xc))
    return z


def beam_ray(
    xc: float, zc: float, th: float, offset: float, height: float
) -> tuple[float, float, float, float]:
    """(px, pz, dx, dz): a sensor ``offset`` along the chassis from its centre (xc, zc) at pitch
    ``th``, ``height`` above the contact line, its unit beam perpendicular to the chassis, down."""
    c, s = math.cos(th), math.sin(th)
    fx, fz = xc + offset * c, zc + offset * s
    return fx - height * s, fz + height * c, s, -c


class ChassisPose:
    """Where the chassis rests for a centre position ``xc``: (z of the contact line under the centre,
    pitch in the stair frame), with the flippers doing what the protocols make them do.

    On the flight and on the level the chassis is a plank on the upper convex hull of the profile
    (:func:`chassis_line`: on the nosings, appendix B's frame). The transitions:

    * ascent, foot: the front flippers are raised to beta (thesis 3.2.4, "aligned with beta"), so
      their underside meets nosing 1 a run before the front axle does and lifts the nose; the pitch
      is the higher of that contact's and the hull's, pivoting on the rear on the floor, up to beta
      as the tracks come to rest on the nosings;
    * ascent, apex: the centre passing the landing edge would drop the nose at once; the lowered
      front flippers let it down onto the landing at ``PITCH_RATE_DEG_PER_IN``, pivoting on the edge;
    * descent, edge: level on the landing until both beams have passed the landing edge (the jump end
      of world sees), then the lowered front flippers carry the nose down, pivoting on the edge, to
      beta over ``0.4 run`` of travel, before the front beam reaches the next nosing: the sensors
      never pass a nosing while level (thesis 3.2.7);
    * descent, foot: the nose meets the floor and the chassis levels out at most
      ``PITCH_RATE_DEG_PER_IN`` (the rear flippers ease the rear off nosing 1).
    """

    def __init__(self, stairs: Staircase, mode: Mode, profile: PlatformProfile) -> None:
        self.stairs, self.mode = stairs, mode
        self.length = profile.chassis_length_in
        self.half = self.length / 2
        self.flipper = profile.flipper_length_in
        self.beta = math.atan2(stairs.rise_in, stairs.run_in)
        self.edge = stairs.nosing(stairs.steps)
        self.tip_from = self.half - profile.ir_rear_x_in + 1.0  # front axle overhang: both beams past
        self.tip_to = self.tip_from + 0.4 * stairs.run_in
        self._x_prev: float | None = None

    def at(self, xc: float, th_prev: float | None) -> tuple[float, float]:
        x_prev, self._x_prev = self._x_prev, xc
        ex, ez = self.edge
        if self.mode == "descend" and xc > ex:
            overhang = ex - (xc - self.half)
            if overhang >= self.tip_from:
                w = min(1.0, (overhang - self.tip_from) / (self.tip_to - self.tip_from))
                th = self.beta * w * w * (3.0 - 2.0 * w)  # smoothstep: no jerk at either end
                return ez + math.tan(th) * (xc - ex), th
        # The plank's horizontal span at the last pitch (a fixed point: the pitch changes slowly).
        span = self.length * math.cos(th_prev or 0.0)
        a, b = support_edge(self.stairs, xc, span)
        target = math.atan((b[1] - a[1]) / (b[0] - a[0]))
        if self.mode == "ascend" and target < self.beta - 1e-9:
            target = max(target, self._flipper_contact(xc, a))
        th = target
        if th_prev is not None and x_prev is not None and abs(target) < abs(th_prev):
            lim = math.radians(PITCH_RATE_DEG_PER_IN) * abs(xc - x_prev)
            th = th_prev + max(-lim, min(lim, target - th_prev))
        return a[1] + math.tan(th) * (xc - a[0]), th

    def _flipper_contact(self, xc: float, pivot: tuple[float, float]) -> float:
        """Highest pitch at which the raised front flipper's underside rests on a nosing ahead of the
        front axle (0 if none is in reach), the chassis pivoting on its rear support ``pivot``."""
        ax, az = pivot
        phi = self.beta  # flipper raised by beta relative to the chassis (thesis 3.2.4)
        best = 0.0
        for k in range(1, self.stairs.steps + 1):
            nx, nz = self.stairs.nosing(k)

            def g(th: float, nx: float = nx, nz: float = nz) -> float:
                fx = xc + self.half * math.cos(th)
                fz = az + math.tan(th) * (xc - ax) + self.half * math.sin(th)
                return (nx - fx) * math.sin(th + phi) - (nz - fz) * math.cos(th + phi)

            fx0 = xc + self.half * math.cos(best)
            if nx <= fx0 or nx - fx0 > self.flipper:
                continue
            if g(best) >= 0.0:  # already clear of this nosing at the best pitch so far
                continue
            lo, hi = best, self.beta
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if g(mid) < 0.0 else (lo, mid)
            best = hi
        return best


class FlightGeometry:
    """Appendix B's ideal flight as numpy arrays, for many chassis positions at once (the estimator).

    Works in the *travel frame* (s horizontal in the direction the robot faces, z up, pitch + nose
    up in that direction), like the kinematic world's body (docs/simulator.md, "Physics"): stair
    x = ``facing`` * s + ``shift``. :meth:`rest_z` is the height at which the rigid chain rear
    flipper tip, rear axle, front axle, front flipper tip rests on the highest supports for a
    *given* pitch (the TCM2's) and flipper angles (the DWTs'): the pose the body takes is then a
    matter of where it is, not of a model of what the flippers did (issue 12).
    """

    def __init__(self, stairs: Staircase, facing: int, shift_in: float, profile: PlatformProfile) -> None:
        self.rise, self.run, self.n, self.x0 = stairs.rise_in, stairs.run_in, stairs.steps, stairs.x0_in
        self.f, self.shift = facing, shift_in
        self.half = profile.chassis_length_in / 2.0
        self.flipper = profile.flipper_length_in
        # Nosings a body point or segment can meet: the chassis and both flippers, either side of C.
        self._k_span = math.ceil(2.0 * (self.half + self.flipper) / self.run) + 2

    def _x(self, s: np.ndarray) -> np.ndarray:
        return self.f * s + self.shift

    def height(self, x: np.ndarray) -> np.ndarray:
        """Stair-frame surface height under x (floor, treads, landing)."""
        k = np.clip(np.floor((x - self.x0) / self.run) + 1.0, 0.0, self.n)
        return np.where(x < self.x0, 0.0, k * self.rise)

    def rest_z(
        self, s: np.ndarray, th: np.ndarray, phi_front_deg: float | None, phi_rear_deg: float | None
    ) -> np.ndarray:  # th: one pitch per cell
        """Height of the contact-line centre C at travel ``s`` and pitch ``th`` (rad): the highest any
        support under a body point or a body segment requires. A flipper whose angle is unknown
        (``None``) is left out (the chassis alone). The body is a chain of points (rear flipper tip,
        rear axle, front axle, front flipper tip), all of them in one array op (the tick's cost)."""
        c, sn = np.cos(th), np.sin(th)
        hx, hz = self.half * c, self.half * sn
        xs, zs = [-hx, hx], [-hz, hz]
        lf = self.flipper
        if phi_rear_deg is not None:
            a = th - math.radians(phi_rear_deg)
            xs.insert(0, -hx - lf * np.cos(a))
            zs.insert(0, -hz - lf * np.sin(a))
        if phi_front_deg is not None:
            a = th + math.radians(phi_front_deg)
            xs.append(hx + lf * np.cos(a))
            zs.append(hz + lf * np.sin(a))
        px, pz = np.stack(xs, axis=-1), np.stack(zs, axis=-1)  # (cells, points), relative to C
        z = (self.height(self._x(s[:, None] + px)) - pz).max(axis=1)
        # Nosings under each segment of the chain, from a window of nosings around C.
        xc = self._x(s)
        k_lo = np.floor((xc - self.x0 - (self.half + lf)) / self.run) + 1.0
        kk = k_lo[:, None] + np.arange(self._k_span)[None, :]
        sk = (self.f * (self.x0 + (kk - 1.0) * self.run - self.shift) - s[:, None])[:, None, :]  # rel. to C
        zk = np.where((kk >= 1) & (kk <= self.n), kk * self.rise, -np.inf)[:, None, :]
        ax, az = px[:, :-1, None], pz[:, :-1, None]  # (cells, segments, 1)
        bx, bz = px[:, 1:, None], pz[:, 1:, None]
        dx = bx - ax
        big = np.abs(dx) > 1e-9
        slope = np.where(big, (bz - az) / np.where(big, dx, 1.0), 0.0)
        under = (sk > np.minimum(ax, bx)) & (sk < np.maximum(ax, bx))
        req = np.where(under, zk - (az + (sk - ax) * slope), -np.inf)
        return np.maximum(z, req.max(axis=(1, 2)))

    def beams(
        self,
        s: np.ndarray,
        z: np.ndarray,
        th: np.ndarray,
        offset_in: float | np.ndarray,
        height_in: float,
        max_in: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(range in, meets a riser, horizontal travel s of the beam's foot on the contact line) of a
        beam ``offset_in`` along the chassis from C, cast from ``height_in`` above the contact line,
        perpendicular to the chassis (gamma = 90 deg), for each cell; ``max_in`` where nothing is hit.
        Any shapes that broadcast (both beams at once: ``offset_in`` of shape (2, 1))."""
        c, sn = np.cos(th), np.sin(th)
        s_foot = self.beam_foot(s, th, offset_in)
        ps, pz = s_foot - height_in * sn, z + offset_in * sn + height_in * c
        px, dx, dz = self._x(ps), self.f * sn, -c
        px, dx, dz = np.broadcast_arrays(px, dx, dz)
        x_end = px + dx * max_in
        xa = np.minimum(px, x_end)
        span = float(np.max(np.abs(dx))) * max_in if np.size(dx) else 0.0
        kn = math.ceil(span / self.run) + 3
        # The surface under the span's near end (0 = floor, n = landing), then the next ones.
        k0 = np.where(xa < self.x0, 0.0, np.clip(np.floor((xa - self.x0) / self.run) + 1.0, 0.0, self.n))
        kk = k0[..., None] + np.arange(kn)  # surfaces: tread kk (0 = floor), riser kk
        pxc, pzc, dxc, dzc = px[..., None], pz[..., None], dx[..., None], dz[..., None]
        # Treads and the floor / landing.
        st = (kk * self.rise - pzc) / dzc
        xt = pxc + dxc * st
        left = np.where(kk <= 0, -np.inf, self.x0 + (kk - 1.0) * self.run)
        right = np.where(kk <= 0, self.x0, np.where(kk >= self.n, np.inf, self.x0 + kk * self.run))
        st = np.where((kk <= self.n) & (st >= 0.0) & (xt >= left) & (xt <= right), st, np.inf)
        # Risers.
        vertical = np.abs(dxc) <= 1e-12
        sr = (self.x0 + (kk - 1.0) * self.run - pxc) / np.where(vertical, 1e-12, dxc)
        zr = pzc + dzc * sr
        on_face = (zr >= (kk - 1.0) * self.rise) & (zr <= kk * self.rise)
        sr = np.where((kk >= 1) & (kk <= self.n) & ~vertical & (sr >= 0.0) & on_face, sr, np.inf)
        t_best, r_best = st.min(axis=-1), sr.min(axis=-1)
        r = np.minimum(t_best, r_best)
        return np.where(r <= max_in, r, max_in), (r_best < t_best).astype(float), s_foot

    def beam_foot(self, s: np.ndarray, th: np.ndarray, offset_in: float | np.ndarray) -> np.ndarray:
        """Horizontal travel s of the foot on the contact line of a beam ``offset_in`` along the
        chassis from C, at pitch ``th``."""
        return s + offset_in * np.cos(th)

    def nosings_passed(self, s_foot: np.ndarray) -> np.ndarray:
        """Nosings at or behind travel ``s_foot`` (the world's ``ir_nosings_passed`` for the foot)."""
        x = self._x(s_foot)
        u = (x - self.x0) / self.run
        if self.f == 1:
            return np.clip(np.floor(u) + 1.0, 0, self.n).astype(np.int64)
        return (self.n - np.clip(np.ceil(u), 0, self.n)).astype(np.int64)
