"""``LoggedSensors``: a sensor log behind the ``Hardware`` interface (raw-log replay, docs/replay.md).

Frame ``i`` of the log is read on tick ``i``, whatever ``t`` the loop passes (the loop's clock is the
log's own, :meth:`LoggedSensors.t_of`); the commands written are kept, since no actuator listens.
"""

from __future__ import annotations

from collections.abc import Sequence

from ipd.core.frames import ActuatorCommand, SensorFrame


class LoggedSensors:
    """The Hardware interface over a list of logged frames: frame i on tick i; commands are kept."""

    def __init__(self, frames: Sequence[SensorFrame]) -> None:
        self.frames = list(frames)
        self.index = 0
        self.commands: list[ActuatorCommand] = []

    def __len__(self) -> int:
        return len(self.frames)

    def t_of(self, k: int) -> float:
        """The logged time of tick ``k``: the clock a replay of the log runs on."""
        return self.frames[k].t

    def read(self, t: float) -> SensorFrame:
        frame = self.frames[self.index]
        self.index += 1
        return frame

    def write(self, command: ActuatorCommand, t: float) -> None:
        self.commands.append(command)

    def close(self) -> None:
        """Nothing to release: the log is in memory."""
