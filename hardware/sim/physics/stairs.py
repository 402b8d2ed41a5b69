"""A real flight for the physics world: rise, run, steps and heading plus what building stairs have.

Geometry in the stair frame of ``ipd.core.stair_geometry`` (x along the flight axis from riser 1's
face, z up from the floor, y across the flight, left positive), inches here, metres in the MJCF.
Each step k (1..N) is its riser board (1 in thick, from the tread below up to its own), the
tread's slab (``TREAD_THICKNESS_IN`` thick) overhanging riser k's face by ``overhang_in`` and, if
``nosing_radius_in`` > 0, its leading edge rounded by a cylinder of that radius. The N-th tread is
the landing, ``landing_depth_in`` deep, with a wall at its back. The sides are walls or open
(a drop to the floor).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ipd.core.stair_geometry import StairParams

IN = 0.0254  # metres per inch: MuJoCo works in SI

# IBC 1011.5.5: nosing projection 0.75-1.25 in on closed risers (0 allowed for open, old flights);
# leading-edge radius at most 9/16 in.
MAX_OVERHANG_IN = 1.25
MAX_NOSING_RADIUS_IN = 9 / 16
TREAD_THICKNESS_IN = 1.0  # a tread slab's nosing thickness (typical timber/concrete nosing)
RISER_THICKNESS_IN = 1.0  # the riser board
WALL_HEIGHT_IN = 36.0  # a side wall's height above the treads (a handrail wall)
# Effective traction coefficient of the Andros' cleated urethane belts on a tread and its nosing
# (engineering figures; cleats hook over an edge, so above rubber-on-concrete's sliding 0.6-0.8):
# wet stone/tile 0.6, sealed concrete 1.0, carpet 1.2 (cleats bite into the pile). A belt climbs a
# flight of pitch beta while tan(beta) < mu; the model's wheel rows are given the friction that
# makes that so (``model.contact_friction``).
FRICTION_RANGE = (0.6, 1.2)

Side = Literal["wall", "open"]


@dataclass(frozen=True, slots=True)
class StairOptions:
    """What a real flight has beyond Set Behavior's four numbers (issue 13)."""

    overhang_in: float = 0.0
    nosing_radius_in: float = 0.0
    friction: float = 1.0  # the belts' traction on treads, nosings, risers, landing (FRICTION_RANGE)
    floor_friction: float = 1.0  # the floor below and nothing else
    landing_depth_in: float = 120.0  # from the last nosing to the landing's back wall
    width_in: float = 44.0  # IBC 1011.2 minimum clear width
    # The top landing is a hall or corridor wider than the flight (IBC 1011.6: at least the flight's
    # width): 120 in lets the 72 in robot (flippers in line) stand at any heading on it, as the
    # floor at the foot does, where the walls end with the flight.
    landing_width_in: float = 120.0
    left: Side = "wall"
    right: Side = "wall"

    def __post_init__(self) -> None:
        if not 0.0 <= self.overhang_in <= MAX_OVERHANG_IN:
            raise ValueError(f"overhang {self.overhang_in} in: must be 0..{MAX_OVERHANG_IN}")
        if not 0.0 <= self.nosing_radius_in <= MAX_NOSING_RADIUS_IN:
            raise ValueError(
                f"nosing radius {self.nosing_radius_in} in: must be 0..{MAX_NOSING_RADIUS_IN:.4f}"
            )
        if not (self.friction > 0.0 and self.floor_friction > 0.0):
            raise ValueError("friction must be positive")
        if self.left not in ("wall", "open") or self.right not in ("wall", "open"):
            raise ValueError("sides are 'wall' or 'open'")


@dataclass(frozen=True, slots=True)
class Flight:
    """The flight's solid geometry: ``params`` and ``options`` together, in inches."""

    params: StairParams
    options: StairOptions

    @property
    def landing_edge_x_in(self) -> float:
        """x of the landing's leading edge (the N-th nosing, overhang included)."""
        return self.nosing_x_in(self.params.steps)

    def nosing_x_in(self, k: int) -> float:
        """x of nosing k's leading edge (1..N): riser k's face minus the overhang."""
        return (k - 1) * self.params.run_in - self.options.overhang_in

    def nosings_x_in(self) -> list[float]:
        return [self.nosing_x_in(k) for k in range(1, self.params.steps + 1)]

    @property
    def end_x_in(self) -> float:
        """The landing's back wall."""
        return self.riser_x_in(self.params.steps) + self.options.landing_depth_in

    def riser_x_in(self, k: int) -> float:
        return (k - 1) * self.params.run_in

    def outline(self) -> list[tuple[float, float]]:
        """The side-view profile (x, z), floor to landing, for pictures (nosings drawn sharp)."""
        p, o = self.params, self.options.overhang_in
        pts = [(-40.0, 0.0)]
        for k in range(1, p.steps + 1):
            x = self.riser_x_in(k)
            z0, z1 = (k - 1) * p.rise_in, k * p.rise_in
            pts += [(x, z0), (x, z1 - TREAD_THICKNESS_IN), (x - o, z1 - TREAD_THICKNESS_IN), (x - o, z1)]
        pts += [(self.end_x_in, p.steps * p.rise_in), (self.end_x_in, p.steps * p.rise_in + WALL_HEIGHT_IN)]
        return pts

    def geoms(self) -> list[tuple[str, str, tuple[float, ...], tuple[float, ...], float]]:
        """Static geoms as (name, type, pos_m, size_m, friction); boxes are (half-sizes), cylinders
        (radius, half-length) along y."""
        p, o = self.params, self.options
        half_w = o.width_in / 2.0
        t, rn, mu = TREAD_THICKNESS_IN, o.nosing_radius_in, o.friction
        out: list[tuple[str, str, tuple[float, ...], tuple[float, ...], float]] = []

        def box(
            name: str, x0: float, x1: float, z0: float, z1: float, y0: float = -half_w, y1: float = half_w
        ):
            c = ((x0 + x1) / 2 * IN, (y0 + y1) / 2 * IN, (z0 + z1) / 2 * IN)
            s = ((x1 - x0) / 2 * IN, (y1 - y0) / 2 * IN, (z1 - z0) / 2 * IN)
            out.append((name, "box", c, s, mu))

        half_land = max(half_w, o.landing_width_in / 2.0)
        for k in range(1, p.steps + 1):
            x = self.riser_x_in(k)
            x_end = x + p.run_in if k < p.steps else self.end_x_in
            top = k * p.rise_in
            if k == p.steps:  # the landing
                box(f"tread{k}", x - o.overhang_in + rn, x_end, top - t, top, -half_land, half_land)
                box(
                    f"riser{k}",
                    x,
                    x + RISER_THICKNESS_IN,
                    (k - 1) * p.rise_in - (t if k > 1 else 0.0),
                    top - t,
                )
                if rn > 0.0:
                    out.append(
                        (
                            f"nosing{k}",
                            "cylinder",
                            ((x - o.overhang_in + rn) * IN, 0.0, (top - rn) * IN),
                            (rn * IN, half_land * IN),
                            mu,
                        )
                    )
                    if t > rn:
                        box(f"nosefill{k}", x - o.overhang_in, x - o.overhang_in + rn, top - t, top - rn)
                continue
            # The riser face as a slab 1 in deep: a solid column under each tread would put every
            # wheel above the flight inside some geom's bounding box (a narrow-phase test each step).
            box(f"riser{k}", x, x + RISER_THICKNESS_IN, (k - 1) * p.rise_in - (t if k > 1 else 0.0), top - t)
            box(f"tread{k}", x - o.overhang_in + rn, x_end, top - t, top)
            if rn > 0.0:
                xn = x - o.overhang_in
                out.append(
                    (
                        f"nosing{k}",
                        "cylinder",
                        ((xn + rn) * IN, 0.0, (top - rn) * IN),
                        (rn * IN, half_w * IN),
                        mu,
                    )
                )
                if t > rn:
                    box(f"nosefill{k}", xn, xn + rn, top - t, top - rn)
        z_land = p.steps * p.rise_in
        box(
            "backwall",
            self.end_x_in,
            self.end_x_in + 6.0,
            0.0,
            z_land + WALL_HEIGHT_IN,
            -half_land,
            half_land,
        )
        # Side walls: beside the flight from riser 1 to the landing's edge (a stairwell), then
        # beside the wider landing; the floor at the foot is open.
        x_edge = self.landing_edge_x_in
        for side, sign in ((o.left, 1.0), (o.right, -1.0)):
            if side != "wall":
                continue
            name = f"wall_{'left' if sign > 0 else 'right'}"
            for suffix, x0, x1, hw in (
                ("", 0.0, x_edge, half_w),
                ("_landing", x_edge, self.end_x_in, half_land),
            ):
                if x1 <= x0:
                    continue
                y0, y1 = (hw, hw + 6.0) if sign > 0 else (-hw - 6.0, -hw)
                box(name + suffix, x0, x1, 0.0, z_land + WALL_HEIGHT_IN, y0, y1)
        return out
