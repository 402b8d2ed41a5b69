"""World B (issue 13): the Andros as a MuJoCo multibody on a real flight, behind ``Hardware``.

``PhysicsRobot`` takes ``SimulatedRobot``'s arguments plus ``StairOptions`` (overhang, rounded
nosings, friction, landing, sides) and gives the same ``GroundTruth`` and hazards. docs/physics_world.md.
"""

import os

# MuJoCo picks its GL backend when first imported; a simulator runs headless, so offscreen EGL unless
# the caller chose otherwise (only ``render`` uses it; stepping needs no GL at all).
os.environ.setdefault("MUJOCO_GL", "egl")

from ipd.hardware.sim.physics.stairs import FRICTION_RANGE, Flight, StairOptions
from ipd.hardware.sim.physics.world import PhysicsRobot

__all__ = ["FRICTION_RANGE", "Flight", "PhysicsRobot", "StairOptions"]
