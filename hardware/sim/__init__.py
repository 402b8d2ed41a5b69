"""The simulated stair worlds: a robot and a staircase behind the ``Hardware`` interface.

``SimulatedRobot`` (issue 4) is the kinematic world, what the tick loop drives by default;
``ipd.hardware.sim.physics.PhysicsRobot`` (issue 13) is world B on MuJoCo. ``make_world`` picks one.
``GroundTruth`` and ``Hazard`` sit beside them for tests and summaries. docs/simulator.md,
docs/physics_world.md.
"""

from typing import Any

from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim.noise import Disturbance, LinearSlip, SensorDropout, SimNoise, YawSlip
from ipd.hardware.sim.world import GroundTruth, Hazard, SimulatedRobot

WORLDS = ("kinematic", "physics")


def make_world(
    kind: str, params: StairParams, direction: str, *, options: Any = None, **robot_kw: Any
) -> Any:
    """A simulated robot on the flight ``params``: ``kind`` "kinematic" (``SimulatedRobot``) or
    "physics" (``PhysicsRobot``, MuJoCo, imported only when asked for). ``robot_kw`` are the
    constructor arguments both share (profile, seed, start_offset_in, start_heading_deg, noise,
    disturbances, start flipper angles). ``options`` (a ``StairOptions``: overhang, rounded
    nosings, friction, landing, sides) shape the physics world's flight; the kinematic world has
    sharp nosings without overhang and ignores them."""
    if kind == "kinematic":
        return SimulatedRobot(params, direction, **robot_kw)  # type: ignore[arg-type]
    if kind == "physics":
        from ipd.hardware.sim.physics import PhysicsRobot

        return PhysicsRobot(params, direction, options=options, **robot_kw)  # type: ignore[arg-type]
    raise ValueError(f"world must be one of {', '.join(WORLDS)}, not {kind!r}")


__all__ = [
    "WORLDS",
    "Disturbance",
    "GroundTruth",
    "Hazard",
    "LinearSlip",
    "SensorDropout",
    "SimNoise",
    "SimulatedRobot",
    "YawSlip",
    "make_world",
]
