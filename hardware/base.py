"""The interface the 20 Hz tick calls, implemented by the real drivers' facade and the simulator."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from ipd.core.frames import ActuatorCommand, SensorFrame


@runtime_checkable
class Hardware(Protocol):
    """Non-blocking sensor read and actuator write, on a clock passed in by the caller."""

    def read(self, t: float) -> SensorFrame:
        """One frame for the tick at time ``t``; never blocks, never raises for device faults."""
        ...

    def write(self, command: ActuatorCommand, t: float) -> None:
        """Hand the tick's command to the actuators (the Andros link itself sends at most 5 Hz)."""
        ...

    def close(self) -> None: ...
