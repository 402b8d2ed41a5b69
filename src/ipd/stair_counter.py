"""The stair counter of thesis 2.3.1 for two GP2D12 sensors, improved to hold over issue 3's envelope.

Signal: raw TLC545 counts, the sensor's own output units. A nosing (convex corner) is the point
nearest the sensor, so the distance has a minimum there and the count, which rises as distance
falls, a maximum; its second difference is the thesis's negative impulse. Counts are the unit in
which the noise is uniform (about one count, ADC quantisation plus Gaussian), so one threshold
holds from 3 to 8 in sensor height; in inches the noise grows with distance squared.

The thesis's rule (one d2 sample below -0.2) is computed and published (``d2``) but not used to
decide: over the envelope the impulse scales with speed (2-8 in/s +-30 %), splits over two samples
when the corner falls between polls, and the 31.25 Hz sensor read at 20 Hz jitters each sample's
instant by up to 32 ms, which makes d2 on the slopes as large as at the corners. The decision here
is a hysteresis (a Schmitt trigger on the turning points): a nosing is a maximum of the 3-median
filtered count that the count then falls ``prominence_counts`` below. Stops do not count (the
count stops changing, it does not turn), single-sample spikes are removed by the median, and the
direction comes from which sensor turns first with a pairing state machine instead of a time
window, so a stop with a nosing between the sensors, and a reversal there, count right.
See docs/stair_counter.md for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

from ipd.filters import FirstDifference, MedianFilter
from ipd.profile import StairCounterTuning

REVERSAL_WAIT_TICKS = 3  # how long a nosing waits for the other sensor to reveal a reversal


class SecondDifference:
    """The thesis chain per sensor: first difference -> 3-median -> first difference (2.3.1)."""

    __slots__ = ("_d1", "_d2", "_median", "value")

    def __init__(self, median_window: int = 3) -> None:
        self._d1 = FirstDifference()
        self._median = MedianFilter(median_window)
        self._d2 = FirstDifference()
        self.value = 0.0  # 0.0 before warm-up

    def reset(self) -> None:
        self._d1.reset()
        self._median.reset()
        self._d2.reset()
        self.value = 0.0

    def update(self, x: float) -> float:
        d1 = self._d1.update(x)
        m = None if d1 is None else self._median.update(d1)
        d2 = None if m is None else self._d2.update(m)
        self.value = 0.0 if d2 is None else d2
        return self.value


class NosingDetector:
    """One sensor: True on the tick a nosing (a maximum of the filtered count) is confirmed.

    States: ``None`` (start-up, direction not yet known), ``"rising"`` (count rising, distance
    falling: approaching a nosing; tracks the maximum), ``"falling"`` (tracks the minimum; a rise
    of ``prominence`` above it is the pocket, the interior corner).
    """

    __slots__ = ("_median", "_state", "hi", "hi_tick", "lo", "prominence", "tick", "y")

    def __init__(self, prominence: float, median_window: int = 3) -> None:
        self.prominence = prominence
        self._median = MedianFilter(median_window)
        self.reset()

    def reset(self) -> None:
        self._median.reset()
        self._state: str | None = None
        self.hi = self.lo = 0.0
        self.hi_tick = 0
        self.tick = 0
        self.y = 0.0

    def update(self, count: float) -> bool:
        self.tick += 1
        y = self._median.update(count)
        if y is None:
            return False
        self.y = y
        p = self.prominence
        if self._state is None:
            return self._start_up(y, p)
        if self._state == "rising":
            if y > self.hi:
                self.hi, self.hi_tick = y, self.tick
            elif y <= self.hi - p:
                return self._turn_down(y)
            return False
        if y < self.lo:
            self.lo = y
        elif y >= self.lo + p:
            self._state, self.hi, self.hi_tick = "rising", y, self.tick
        return False

    def _start_up(self, y: float, p: float) -> bool:
        """Before the first turn the direction is unknown, so the first turn decides it and never
        counts (a trace may start just past a nosing; the landing edge is end of world's)."""
        if self.hi_tick == 0:  # the first filtered sample
            self.hi = self.lo = y
            self.hi_tick = self.tick
        if y > self.hi:
            self.hi, self.hi_tick = y, self.tick
        self.lo = min(self.lo, y)
        if y >= self.lo + p:
            self._state, self.hi, self.hi_tick = "rising", y, self.tick
        elif y <= self.hi - p:
            self._state, self.lo = "falling", y
        return False

    def turning_down_near(self, tick: int) -> bool:
        """Rising with its maximum within a tick of ``tick`` and already below it: about to turn."""
        return self._state == "rising" and abs(self.hi_tick - tick) <= 1 and self.y < self.hi

    def _turn_down(self, y: float) -> bool:
        self._state, self.lo = "falling", y
        return True


@dataclass(frozen=True, slots=True)
class StepEvent:
    tick: int
    delta: int  # +1 front first, -1 rear first
    count: int


class StairCounter:
    """Two :class:`NosingDetector` s and the pairing that turns their nosings into signed steps.

    ``pending`` is the sensor that has crossed a nosing the other has not. A nosing on one sensor
    with nothing pending counts at once (front +1, rear -1: thesis 2.3.1, so the delay is the
    detector's, not the 1 in spacing's); the other sensor's nosing then confirms it; the same
    sensor turning again means it went back over that nosing, and the step is taken off.
    """

    def __init__(self, tuning: StairCounterTuning | None = None) -> None:
        self.tuning = tuning or StairCounterTuning()
        t = self.tuning
        self.front = NosingDetector(t.prominence_counts, t.median_window)
        self.rear = NosingDetector(t.prominence_counts, t.median_window)
        self.d2_front = SecondDifference(t.median_window)
        self.d2_rear = SecondDifference(t.median_window)
        self.count = 0
        self.pending: str | None = None
        self._deferred: tuple[str, int, int] | None = None
        self.tick = 0

    def reset(self) -> None:
        """Zero the count and forget the signal history."""
        for part in (self.front, self.rear, self.d2_front, self.d2_rear):
            part.reset()
        self.count = 0
        self.pending = None
        self._deferred = None
        self.tick = 0

    def credit(self, delta: int) -> None:
        """Count a step found by other means (the landing edge, by end of world) as if both
        sensors had crossed it: the detectors' own first turn there does not count."""
        self.count += delta
        self.pending = None

    def update(self, front_count: float | None, rear_count: float | None) -> int:
        """Feed one 20 Hz sample of each sensor (``None``: no new sample); returns +1/-1/0."""
        self.tick += 1
        f = r = False
        if front_count is not None:
            self.d2_front.update(front_count)
            f = self.front.update(front_count)
        if rear_count is not None:
            self.d2_rear.update(rear_count)
            r = self.rear.update(rear_count)
        if f and r:
            if abs(self.front.hi_tick - self.rear.hi_tick) <= 1:
                return 0  # both turned at once: the robot reversed on a slope, no nosing
            order = ("front", "rear") if self.front.hi_tick < self.rear.hi_tick else ("rear", "front")
            return self._nosing(order[0]) + self._nosing(order[1])
        if self._deferred is not None:
            sensor, hx, since = self._deferred
            other = self.rear if sensor == "front" else self.front
            if (r if sensor == "front" else f) and abs(other.hi_tick - hx) <= 1:
                self._deferred = None
                return 0  # the other sensor turned at the same instant: a reversal
            if self.tick - since >= REVERSAL_WAIT_TICKS or not other.turning_down_near(hx):
                self._deferred = None
                delta = self._nosing(sensor)
                return delta + self._single(f and sensor != "front", r and sensor != "rear")
            return 0
        return self._single(f, r)

    def _single(self, f: bool, r: bool) -> int:
        for sensor, fired, other in (("front", f, self.rear), ("rear", r, self.front)):
            if fired:
                hx = (self.front if sensor == "front" else self.rear).hi_tick
                if other.turning_down_near(hx):
                    self._deferred = (sensor, hx, self.tick)  # maybe a reversal: wait and see
                    return 0
                return self._nosing(sensor)
        return 0

    def _nosing(self, sensor: str) -> int:
        sign = 1 if sensor == "front" else -1
        if self.pending is None:
            self.pending = sensor
            self.count += sign
            return sign
        if self.pending != sensor:
            self.pending = None  # the other sensor caught up: the step is confirmed
            return 0
        self.pending = None  # the same sensor went back over the nosing it had crossed
        self.count -= sign
        return -sign


def count_trace(
    front: list[float], rear: list[float], tuning: StairCounterTuning | None = None
) -> list[StepEvent]:
    """Run a counter over whole sample lists; the events with their sample index (0-based)."""
    counter = StairCounter(tuning)
    events = []
    for i, (f, r) in enumerate(zip(front, rear, strict=True)):
        delta = counter.update(f, r)
        if delta:
            events.append(StepEvent(i, delta, counter.count))
    return events
