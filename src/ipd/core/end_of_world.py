"""End of world (thesis 2.3.1): the landing edge seen from a level chassis.

On a landing the readings stay constant; when a sensor passes over the edge the distance jumps by
about one rise (a step, not the V of a nosing on the flight). The detector keeps a baseline of the
3-median filtered distance while it is level and fires, once, on the first filtered sample more
than ``jump_in`` beyond it. Armed for a descent; latched until re-armed.
"""

from __future__ import annotations

from ipd.core.filters import MedianFilter


class EndOfWorld:
    def __init__(self, jump_in: float = 2.5, median_window: int = 3) -> None:
        self.jump_in = jump_in
        self._median = MedianFilter(median_window)
        self.armed = False
        self.detected = False
        self.baseline: float | None = None

    def arm(self) -> None:
        self._median.reset()
        self.armed, self.detected, self.baseline = True, False, None

    def disarm(self) -> None:
        self.armed = False

    def update(self, distance_in: float | None) -> bool:
        """Feed the leading sensor's distance; True only on the tick the edge is found."""
        if not self.armed or self.detected or distance_in is None:
            return False
        d = self._median.update(distance_in)
        if d is None:
            return False
        if self.baseline is None:
            self.baseline = d
            return False
        if d - self.baseline > self.jump_in:
            self.detected = True
            return True
        # Follow a level reading slowly (0.1 per sample): drift and noise, not a jump.
        self.baseline += 0.1 * (d - self.baseline)
        return False
