"""The robot's body resting on the stair profile: a kinematic, quasi-static pose solver.

The model (docs/simulator.md, "Physics"): the robot is a rigid polyline in the vertical plane of the
flight axis, rear flipper tip -> rear axle -> front axle -> front flipper tip, with the main-track
contact line between the axles (the track wheels' radius is folded into the contact line). Its
centre C (mid-point of the contact line, where the centre of mass is taken to be) moves along the
flight by the tracks; gravity settles the body onto the highest supports under it. For a given
horizontal position of C the resting pitch is where the supports ahead of C and the supports behind
C hold C at the same height: with F(theta) the height C must have to clear every contact ahead of it
and R(theta) the same behind it, F falls and R rises with pitch, and the pose is the root of
F - R. Supports are the profile's convex corners (nosings) under a body segment and the surface
under each body point; flippers take part wherever they touch, so a lowered front flipper catches the
nose at the apex and a raised one rides up onto the first nosing.

Everything here runs in the *travel frame*: s horizontal in the direction the robot faces at the start
(up the flight for an ascent, down it for a descent), z up, pitch positive nose-up in that frame.
Plain floats and ``math`` only: this runs every tick (issue 4 asks for >= 20,000 ticks/s).
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right

from ipd.core.profile import PlatformProfile
from ipd.core.stair_geometry import Staircase

_MAX_PITCH = math.radians(80.0)
_NEG_INF = -math.inf


class StairTerrain:
    """The staircase seen in the travel frame: ``facing`` = +1 (ascent) or -1 (descent, mirrored x)."""

    def __init__(self, stair: Staircase, facing: int) -> None:
        self.stair = stair
        self.facing = facing
        verts = sorted((facing * x, z) for x, z in (stair.nosing(k) for k in range(1, stair.steps + 1)))
        self.vertex_s = [v[0] for v in verts]
        self.vertex_z = [v[1] for v in verts]
        self._x0, self._run, self._rise, self._n = stair.x0_in, stair.run_in, stair.rise_in, stair.steps

    def height(self, s: float) -> float:
        """Surface height under travel coordinate ``s`` (same as ``Staircase.height``, inlined)."""
        x = self.facing * s
        if x < self._x0:
            return 0.0
        k = int((x - self._x0) // self._run) + 1
        return (k if k < self._n else self._n) * self._rise

    def nosings_behind(self, s: float) -> int:
        """Nosings at or behind travel coordinate ``s`` (passed by a point at ``s`` moving forward)."""
        return bisect_right(self.vertex_s, s)


class BodyPose:
    """Solves the resting pitch and height of the body for a centre position and flipper angles."""

    def __init__(self, terrain: StairTerrain, profile: PlatformProfile) -> None:
        self.terrain = terrain
        self.half = profile.chassis_length_in / 2.0
        self.flipper = profile.flipper_length_in

    def points(
        self, theta: float, phi_front_deg: float, phi_rear_deg: float
    ) -> tuple[tuple[float, float], ...]:
        """Body points relative to C (dx, dz): rear tip, rear axle, front axle, front tip."""
        c, s = math.cos(theta), math.sin(theta)
        pf, pr = math.radians(phi_front_deg), math.radians(phi_rear_deg)
        hx, hz, lf = self.half * c, self.half * s, self.flipper
        return (
            (-hx - lf * math.cos(theta - pr), -hz - lf * math.sin(theta - pr)),
            (-hx, -hz),
            (hx, hz),
            (hx + lf * math.cos(theta + pf), hz + lf * math.sin(theta + pf)),
        )

    def _front_rear(self, sc: float, theta: float, cpf: float, spf: float, cpr: float, spr: float):
        """(F, R): the height C needs to clear every contact ahead of / behind it at pitch ``theta``."""
        c, s = math.cos(theta), math.sin(theta)
        lf = self.flipper
        hx, hz = self.half * c, self.half * s
        fx, fz = hx + lf * (c * cpf - s * spf), hz + lf * (s * cpf + c * spf)
        rx, rz = -hx - lf * (c * cpr + s * spr), -hz - lf * (s * cpr - c * spr)
        # Body points on the surface under them (StairTerrain.height, inlined: this is the hot loop).
        ter = self.terrain
        fc, x0, run, rise, n = ter.facing, ter._x0, ter._run, ter._rise, ter._n
        f = r = _NEG_INF
        for px, pz in ((rx, rz), (-hx, -hz), (hx, hz), (fx, fz)):
            x = fc * (sc + px)
            if x < x0:
                req = -pz
            else:
                k = int((x - x0) // run) + 1
                req = (k if k < n else n) * rise - pz
            if px > 0.0:
                if req > f:
                    f = req
            elif req > r:
                r = req
        # Nosings under each body segment.
        vs, vz = self.terrain.vertex_s, self.terrain.vertex_z
        for ax, az, bx, bz in ((rx, rz, -hx, -hz), (-hx, -hz, hx, hz), (hx, hz, fx, fz)):
            if ax > bx:
                ax, az, bx, bz = bx, bz, ax, az
            i = bisect_left(vs, sc + ax)
            j = bisect_right(vs, sc + bx)
            if i >= j:
                continue
            slope = (bz - az) / (bx - ax) if bx > ax else 0.0
            for k in range(i, j):
                dx = vs[k] - sc
                req = vz[k] - (az + (dx - ax) * slope)
                if dx > 0.0:
                    if req > f:
                        f = req
                elif req > r:
                    r = req
        return f, r

    def rest(
        self, sc: float, theta_guess: float, phi_front_deg: float, phi_rear_deg: float
    ) -> tuple[float, float]:
        """(pitch_rad, z_c): the resting pose with C at travel coordinate ``sc``.

        Brackets the root of F - R from the previous pitch outwards (so a vanished support shows as a
        sudden pitch change: the nose drop), then Illinois regula falsi.
        """
        pf, pr = math.radians(phi_front_deg), math.radians(phi_rear_deg)
        cpf, spf, cpr, spr = math.cos(pf), math.sin(pf), math.cos(pr), math.sin(pr)
        fr = self._front_rear
        a = theta_guess
        f, r = fr(sc, a, cpf, spf, cpr, spr)
        ga = f - r
        if ga == 0.0:
            return a, f
        step = 0.02 if ga > 0.0 else -0.02
        b = a + step
        while True:
            b = min(max(b, -_MAX_PITCH), _MAX_PITCH)
            f, r = fr(sc, b, cpf, spf, cpr, spr)
            gb = f - r
            if (gb > 0.0) != (ga > 0.0) or gb == 0.0:
                break
            if b in (-_MAX_PITCH, _MAX_PITCH):
                return b, max(f, r)
            a, ga = b, gb
            step *= 1.6
            b = a + step
        if gb == 0.0:
            return b, f
        # Illinois regula falsi on [a, b]; g is monotone (F falls, R rises), piecewise smooth.
        side = 0
        theta = b
        for _ in range(40):
            theta = (a * gb - b * ga) / (gb - ga)
            f, r = fr(sc, theta, cpf, spf, cpr, spr)
            g = f - r
            if g == 0.0 or abs(b - a) < 1e-7:
                break
            if (g > 0.0) == (gb > 0.0):
                b, gb = theta, g
                if side == -1:
                    ga *= 0.5
                side = -1
            else:
                a, ga = theta, g
                if side == 1:
                    gb *= 0.5
                side = 1
            if abs(g) < 1e-9:
                break
        return theta, max(f, r)
