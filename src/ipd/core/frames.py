"""What crosses the hardware boundary once a tick: a ``SensorFrame`` in, an ``ActuatorCommand`` out."""

from __future__ import annotations

import math
from dataclasses import dataclass

NEVER = math.inf


@dataclass(frozen=True, slots=True)
class SensorFrame:
    """One 20 Hz sample of every sensor, raw and converted (ARCHITECTURE.md, "One tick").

    ``*_age_s`` is the time since that device last delivered a *new* sample (0.0 when it did so for
    this tick, ``inf`` if never). A value that is not fresh is the last one seen, flagged by its age,
    never silently repeated as new. ``None`` means no value has ever arrived. ``faults`` names
    device faults seen this tick (e.g. ``"compass:closed"``).
    """

    t: float
    ir_front_adc: int | None = None
    ir_rear_adc: int | None = None
    ir_front_in: float | None = None
    ir_rear_in: float | None = None
    dwt_front_v: float | None = None
    dwt_rear_v: float | None = None
    track_front_deg: float | None = None
    track_rear_deg: float | None = None
    heading_deg: float | None = None
    pitch_deg: float | None = None
    roll_deg: float | None = None
    ir_age_s: float = NEVER
    dwt_age_s: float = NEVER
    compass_age_s: float = NEVER
    faults: tuple[str, ...] = ()

    @property
    def ir_fresh(self) -> bool:
        return self.ir_age_s == 0.0

    @property
    def dwt_fresh(self) -> bool:
        return self.dwt_age_s == 0.0

    @property
    def compass_fresh(self) -> bool:
        return self.compass_age_s == 0.0


@dataclass(frozen=True, slots=True)
class ActuatorCommand:
    """The IPD's output for one tick, in JAUS wrench percent and flipper rate percent.

    ``linear_x_pct``: propulsive linear X (+ forward), -100..100.
    ``rotational_z_pct``: propulsive rotational Z (+ clockwise from above, heading increases), -100..100.
    ``front_track_pct`` / ``rear_track_pct``: flipper rate, + raises the tip, -100..100.
    """

    linear_x_pct: float = 0.0
    rotational_z_pct: float = 0.0
    front_track_pct: float = 0.0
    rear_track_pct: float = 0.0

    @property
    def is_stop(self) -> bool:
        return not (self.linear_x_pct or self.rotational_z_pct or self.front_track_pct or self.rear_track_pct)

    def clamped(self) -> ActuatorCommand:
        c = _clamp_pct
        return ActuatorCommand(
            c(self.linear_x_pct), c(self.rotational_z_pct), c(self.front_track_pct), c(self.rear_track_pct)
        )


STOP = ActuatorCommand()


def _clamp_pct(v: float) -> float:
    return -100.0 if v < -100.0 else 100.0 if v > 100.0 else float(v)
