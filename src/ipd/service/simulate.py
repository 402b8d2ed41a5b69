"""One whole behaviour (stair ascent or descent) in the simulated stair world (``ipd sim``, the
campaign, ``ipd sim --record``).

The world (the kinematic :class:`~ipd.hardware.sim.SimulatedRobot` or the MuJoCo physics world,
``ipd.hardware.sim.make_world``) is built from the command line's stairs, start
pose, seed and disturbances; the run is :func:`ipd.service.closed_loop.run_closed_loop` over it, with
the robot's ground truth as the truth callback. The controller sees only the sensor frames and the
Set Behavior datagram (rise and run in whole inches); the truth goes into the summary alone.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from py_trees.common import Status

from ipd.core.perception import Percepts
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.core.stair_surface import SurfaceSpec
from ipd.hardware.base import Hardware
from ipd.hardware.sim import Disturbance, SimNoise, make_world
from ipd.service.closed_loop import (
    SETTLE_S,
    ClosedLoopTick,
    default_max_time_s,
    run_closed_loop,
    world_summary,
)
from ipd.service.closed_loop import failure_reason as rows_failure_reason
from ipd.trees.runner import BehaviorRunner

__all__ = [
    "SETTLE_S",
    "SimTick",
    "default_max_time_s",
    "failure_reason",
    "kinematic_surface",
    "run_behavior",
    "sim_world",
    "world_summary",
]


@dataclass(frozen=True, slots=True)
class SimTick:
    """One tick of a simulated run for observers that need the world itself (the video renderers):
    the loop's tick, the simulated robot after it, and the protocol stage the controller is in."""

    tick: ClosedLoopTick
    robot: Hardware

    @property
    def k(self) -> int:
        return self.tick.k

    @property
    def t(self) -> float:
        return self.tick.t

    @property
    def percepts(self) -> Percepts | None:
        return self.tick.percepts

    @property
    def truth(self) -> Any:
        """The world's ground truth after the tick (for summaries and tests, never the controller)."""
        return self.tick.truth

    @property
    def stage(self) -> int | None:
        """The protocol stage the controller is in after the tick (``None`` with no behaviour)."""
        return self.tick.result.record.get("stage")

    @property
    def stage_name(self) -> str:
        return self.tick.result.record.get("stage_name") or ""


def kinematic_surface(
    seed: int, texture_rms_in: float = 0.0, overhang_in: float = 0.0, nosing_radius_in: float = 0.0
) -> SurfaceSpec | None:
    """What the kinematic world's beams see beyond appendix B's profile (issue 12): a texture fixed
    to the surface and seeded by the run's ``seed`` (``ipd sim --seed``), a square nosing overhang,
    its rounding; None for the ideal flight (old runs unchanged)."""
    spec = SurfaceSpec(
        texture_rms_in=texture_rms_in,
        texture_seed=seed,
        overhang_in=overhang_in,
        nosing_radius_in=nosing_radius_in,
    )
    return None if spec.ideal else spec


def sim_world(
    direction: str,
    params: StairParams,
    *,
    profile: PlatformProfile = ANDROS,
    seed: int = 0,
    disturbances: Sequence[Disturbance] = (),
    noise: SimNoise | None = None,
    start_offset_in: float | None = None,
    start_heading_deg: float | None = None,
    world: str = "kinematic",
    stair_options: Any = None,
    surface: SurfaceSpec | None = None,
) -> Hardware:
    """The simulated robot at the foot (ascend) or the top (descend) of the true flight ``params``,
    in ``world`` ("kinematic" or "physics"; ``stair_options`` shape the physics world's flight,
    ``surface`` what the kinematic world's beams see: texture, nosing overhang and rounding, issue 12)."""
    kw: dict[str, Any] = {"profile": profile, "seed": seed, "disturbances": tuple(disturbances)}
    if surface is not None and not surface.ideal:
        if world != "kinematic":
            raise ValueError("surface: the kinematic world's; the physics world takes stair_options")
        kw["surface"] = surface
    if start_offset_in is not None:
        kw["start_offset_in"] = start_offset_in
    if start_heading_deg is not None:
        kw["start_heading_deg"] = start_heading_deg
    if noise is not None:
        kw["noise"] = noise
    return make_world(world, params, direction, options=stair_options, **kw)


def run_behavior(
    direction: str,
    params: StairParams,
    *,
    profile: PlatformProfile = ANDROS,
    seed: int = 0,
    controller: str = "predictive",
    disturbances: Sequence[Disturbance] = (),
    noise: SimNoise | None = None,
    start_offset_in: float | None = None,
    start_heading_deg: float | None = None,
    max_time_s: float | None = None,
    observer: Callable[[SimTick], None] | None = None,
    trace: str | os.PathLike[str] | None = None,
    world: str = "kinematic",
    stair_options: Any = None,
    surface: SurfaceSpec | None = None,
) -> dict[str, Any]:
    """Run ``direction`` ("ascend" / "descend") on the flight ``params`` in ``world``; return the
    summary dict (with ``trace``, the file written, when ``trace`` is given). ``observer``: called
    after every tick with a :class:`SimTick`."""
    robot = sim_world(
        direction,
        params,
        profile=profile,
        seed=seed,
        disturbances=disturbances,
        noise=noise,
        start_offset_in=start_offset_in,
        start_heading_deg=start_heading_deg,
        world=world,
        stair_options=stair_options,
        surface=surface,
    )
    header = {
        "hardware": "sim",
        "source": "ipd sim --record",
        "stairs": {"rise_in": params.rise_in, "run_in": params.run_in, "steps": params.steps},
        "stair_heading_deg": params.heading_deg,
        "start": "bottom" if direction == "ascend" else "top",
        "seed": seed,
        "world": world,
    }
    summary, path = run_closed_loop(
        robot,
        params,
        direction,
        profile=profile,
        controller=controller,
        seed=seed,
        max_time_s=max_time_s,
        truth=lambda: robot.truth,
        trace=trace,
        header=header,
        on_tick=None if observer is None else (lambda tick: observer(SimTick(tick, robot))),
    )
    summary["world"] = world
    if surface is not None and not surface.ideal:
        summary["surface"] = {
            "texture_rms_in": surface.texture_rms_in,
            "overhang_in": surface.overhang_in,
            "nosing_radius_in": surface.nosing_radius_in,
        }
    if trace is not None:
        summary["trace"] = path
    return summary


def failure_reason(runner: BehaviorRunner) -> str:
    """The feedback of the deepest failed node of a finished runner ("" unless it failed)."""
    if runner.status is not Status.FAILURE:
        return ""
    return rows_failure_reason(runner.snapshot())
