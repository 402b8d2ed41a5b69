"""The simulated stair world (issue 4): a robot and a staircase behind the ``Hardware`` interface.

``SimulatedRobot`` is what the tick loop drives; ``GroundTruth`` and ``Hazard`` sit beside it for tests
and summaries. Physics, sensors and hazard rules are described in docs/simulator.md.
"""

from ipd.hardware.sim.noise import Disturbance, LinearSlip, SensorDropout, SimNoise, YawSlip
from ipd.hardware.sim.world import GroundTruth, Hazard, SimulatedRobot

__all__ = [
    "Disturbance",
    "GroundTruth",
    "Hazard",
    "LinearSlip",
    "SensorDropout",
    "SimNoise",
    "SimulatedRobot",
    "YawSlip",
]
