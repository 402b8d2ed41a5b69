"""The IPD's fuzzy sets, one home each (thesis 3.2.1): the align-platform turn-speed table, the skew
alignment bands and the flipper below / around / above sets.

The thesis's "fuzzy" sets are crisp bands on an absolute error; the output of a band is a speed in
percent of the actuator's maximum. Directions follow ``ipd.core.profile``: a positive rotation turns
clockwise (heading increases), a positive flipper rate raises the tip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


@dataclass(frozen=True, slots=True)
class Band:
    """Errors with ``lower_deg <= |error| < upper_deg`` map to ``output_pct``."""

    lower_deg: float
    upper_deg: float
    output_pct: float

    def contains(self, abs_error_deg: float) -> bool:
        return self.lower_deg <= abs_error_deg < self.upper_deg


@dataclass(frozen=True, slots=True)
class BandTable:
    """An ordered set of bands; the first band containing |error| gives the output."""

    bands: tuple[Band, ...]

    def lookup(self, abs_error_deg: float) -> float | None:
        for band in self.bands:
            if band.contains(abs_error_deg):
                return band.output_pct
        return None


ALIGN_TURN_SPEED = BandTable(
    (
        Band(90.0, math.inf, 100.0),  # "greater than 90 degrees: maximum speed"
        Band(60.0, 90.0, 75.0),
        Band(25.0, 60.0, 50.0),
        Band(0.0, 25.0, 25.0),
    )
)
"""Align platform (thesis 3.2.3): |stair heading - compass heading| -> turn speed, percent."""

ALIGN_TOLERANCE_DEG = 4.0
"""Align platform is done within +-4 deg (thesis 3.2.3, 4.3)."""

SKEW_CORRECTION = BandTable(
    (
        Band(5.0, 10.0, 15.0),  # "greater than 5 but less than 10: 15 %"
        Band(10.0, 25.0, 25.0),  # "between 10 and 25: 25 %"
    )
)
"""Skew alignment (thesis 3.2.3): |slip| -> counter-rotation speed, percent."""

SKEW_STOP_DEG = 25.0
"""Beyond 25 deg the slip "approaches a non-recoverable state": stop the robot (thesis 3.2.3)."""

SKEW_TOLERANCE_DEG = 6.0
"""Skew rotation halts once the error is under 6 deg (thesis 3.2.3)."""

TRACK_TOLERANCE_DEG = 1.0
"""Set Auxiliary Actuators: "around" the target is within +-1 deg (thesis 3.2.3, fig. 3-3, 4.2)."""


def heading_error_deg(target_deg: float, current_deg: float) -> float:
    """Signed error target - current, taken the shortest way round, in [-180, 180).

    The thesis (3.2.3) turns clockwise for a positive difference, counter-clockwise for a negative
    one, and reverses both when |difference| > 180: wrapping the difference is the same rule.
    """
    return (target_deg - current_deg + 180.0) % 360.0 - 180.0


def align_turn_pct(error_deg: float, tolerance_deg: float = ALIGN_TOLERANCE_DEG) -> float:
    """Signed rotational-Z percent for the align platform function (0 inside the tolerance)."""
    a = abs(error_deg)
    if a <= tolerance_deg:
        return 0.0
    speed = ALIGN_TURN_SPEED.lookup(a) or 0.0
    return math.copysign(speed, error_deg)


class SkewVerdict(Enum):
    """What the skew alignment guard makes of one heading error."""

    HOLD = "hold"  # inside the tolerance: no rotation
    CORRECT = "correct"  # turn against the slip
    STOP = "stop"  # beyond 25 deg: stop the robot, fail the behaviour


def skew_verdict(error_deg: float, tolerance_deg: float = SKEW_TOLERANCE_DEG) -> tuple[SkewVerdict, float]:
    """Skew alignment bands (thesis 3.2.3): verdict and the signed rotational-Z percent.

    ``error_deg`` is stair heading - robot heading; turning by its sign turns against the slip. The
    5 deg lower edge of the first band lies inside the 6 deg tolerance, so errors in 5..6 deg hold.
    """
    a = abs(error_deg)
    if a > SKEW_STOP_DEG:
        return SkewVerdict.STOP, 0.0
    if a < tolerance_deg:
        return SkewVerdict.HOLD, 0.0
    speed = SKEW_CORRECTION.lookup(a) or SKEW_CORRECTION.bands[-1].output_pct
    return SkewVerdict.CORRECT, math.copysign(speed, error_deg)


class TrackSet(Enum):
    """The three fuzzy sets of Set Auxiliary Actuators (thesis 3.2.3, fig. 3-3)."""

    BELOW = "below"  # rotate counter-clockwise (seen from the left side): raise the tip, + rate
    AROUND = "around"  # stop: within the tolerance
    ABOVE = "above"  # rotate clockwise: lower the tip, - rate


def track_set(angle_deg: float, target_deg: float, tolerance_deg: float = TRACK_TOLERANCE_DEG) -> TrackSet:
    """Which of below / around / above the track angle lies in."""
    if angle_deg < target_deg - tolerance_deg:
        return TrackSet.BELOW
    if angle_deg > target_deg + tolerance_deg:
        return TrackSet.ABOVE
    return TrackSet.AROUND


TRACK_DIRECTION = {TrackSet.BELOW: 1.0, TrackSet.AROUND: 0.0, TrackSet.ABOVE: -1.0}
"""Sign of the flipper rate for each set (+ raises the tip)."""
