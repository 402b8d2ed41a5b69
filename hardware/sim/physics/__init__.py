"""World B (issue 13): the Andros as a MuJoCo multibody on a real flight, behind ``Hardware``.

``PhysicsRobot`` takes ``SimulatedRobot``'s arguments plus ``StairOptions`` (overhang, rounded
nosings, friction, landing, sides) and gives the same ``GroundTruth`` and hazards. docs/physics_world.md.
"""

from ipd.hardware.sim.physics.stairs import FRICTION_RANGE, Flight, StairOptions
from ipd.hardware.sim.physics.world import PhysicsRobot

__all__ = ["FRICTION_RANGE", "Flight", "PhysicsRobot", "StairOptions"]
