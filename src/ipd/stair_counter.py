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
count stops changing, it does not turn), single-sample spikes are removed by the median, a gate
learned from the accepted nosings (their level and swing) rejects turns far below the nosing
level, the direction comes from which sensor turns first with a pairing state machine instead of
a time window, and a trend test across the 1-inch pair tells a crossing from a reversal.
See docs/stair_counter.md for the rules against the thesis and the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

from ipd.filters import FirstDifference, MedianFilter
from ipd.profile import StairCounterTuning

REVERSAL_WAIT_TICKS = 4  # how long a nosing may wait for the other sensor's trend (0.2 s)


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

    A Schmitt trigger on the 3-median of the count: ``"rising"`` tracks the maximum ``hi`` and turns
    down when the count falls ``prominence`` below it; ``"falling"`` tracks the minimum and turns up
    ``prominence`` above it (the pocket, the interior corner). ``None`` is start-up: the first turn
    only sets the direction and never counts (a trace may start just past a nosing).

    A turn down is a nosing only if it also has the geometry of one (the chassis rides on the
    nosings, so every nosing is at the same distance, the sensor height, and the pocket before it
    is a pocket depth deeper): its rise from the lowest count since the last nosing is at least
    ``depth_frac`` of the learned nosing-to-pocket swing ``swing``, and its peak is no more than
    ``level_frac`` of that swing below the learned nosing ``level``. Both are learned from the
    nosings accepted so far (the first is accepted on the hysteresis alone), so the test scales
    with rise, run and sensor height, and turns of the reading caused by the chassis pitching at the
    foot or the apex (a few counts, far from the nosing level) are not counted.
    """

    __slots__ = (
        "_median",
        "_state",
        "base",
        "depth_frac",
        "hi",
        "hi_tick",
        "level",
        "level_frac",
        "lo",
        "prominence",
        "swing",
        "tick",
        "y",
    )

    def __init__(
        self, prominence: float, median_window: int = 3, depth_frac: float = 0.0, level_frac: float = 0.6
    ) -> None:
        self.prominence = prominence
        self.depth_frac = depth_frac
        self.level_frac = level_frac
        self._median = MedianFilter(median_window)
        self.reset()

    def reset(self) -> None:
        self._median.reset()
        self._state: str | None = None
        self.hi = self.lo = self.base = 0.0
        self.hi_tick = 0
        self.tick = 0
        self.y = 0.0
        self.swing: float | None = None
        self.level: float | None = None

    @property
    def state(self) -> str | None:
        return self._state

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
            self.base = min(self.base, y)
        elif y >= self.lo + p:
            self._state, self.hi, self.hi_tick = "rising", y, self.tick
        return False

    def _start_up(self, y: float, p: float) -> bool:
        if self.hi_tick == 0:  # the first filtered sample
            self.hi = self.lo = self.base = y
            self.hi_tick = self.tick
        if y > self.hi:
            self.hi, self.hi_tick = y, self.tick
        self.lo = min(self.lo, y)
        self.base = self.lo
        if y >= self.lo + p:
            self._state, self.hi, self.hi_tick = "rising", y, self.tick
        elif y <= self.hi - p:
            self._state, self.lo, self.base = "falling", y, y
        return False

    def force_passed(self, forget: bool = False) -> None:
        """This sensor has just crossed a nosing found by other means (the landing edge). The
        landing reading does not seed the nosing level: a descent on lowered flippers may ride the
        first steps well above the stair line (the simulator's protocol-2 descent sees them 8-9 in
        away at 4 in sensor height), so the level is learned from the flight's own nosings;
        ``forget`` drops what was learned before (turns of the reading on the landing)."""
        self._state, self.lo, self.base = "falling", self.y, self.y
        if forget:
            self.level = self.swing = None

    def turning_down_near(self, tick: int) -> bool:
        """Rising with its maximum within a tick of ``tick`` and already below it: about to turn."""
        return self._state == "rising" and abs(self.hi_tick - tick) <= 1 and self.y < self.hi

    def _turn_down(self, y: float) -> bool:
        hi, depth = self.hi, self.hi - self.base
        self._state, self.lo = "falling", y
        if (
            self.swing is not None
            and self.level is not None
            and (depth < self.depth_frac * self.swing or hi < self.level - self.level_frac * self.swing)
        ):
            return False  # a turn of the reading, not a nosing: keep the base
        self.base = y
        self.swing = depth if self.swing is None else self.swing + 0.3 * (depth - self.swing)
        self.level = hi if self.level is None else self.level + 0.3 * (hi - self.level)
        return True


@dataclass(frozen=True, slots=True)
class StepEvent:
    tick: int
    delta: int  # +1 front first, -1 rear first
    count: int


class StairCounter:
    """Two :class:`NosingDetector` s and the pairing that turns their nosings into signed steps.

    ``pending`` is the sensor that has crossed a nosing the other has not (the nosing is between
    the sensors). A nosing on one sensor with nothing pending counts at once (front +1, rear -1:
    thesis 2.3.1, so the delay is the detector's, not the 1 in spacing's); the other sensor's nosing
    then confirms it; the same sensor turning again means it went back over that nosing, and the
    step is taken off.

    Reversal test (a turning point alone cannot tell a crossing from the robot turning back just
    short of a nosing): a crossing changes the trend of one sensor only, a reversal both at once.
    With nothing between the sensors both beams are on the same face, so when one crosses a nosing
    the other is still approaching it (its count goes on rising); with a nosing between them they
    are on opposite faces, so the other moves away from it (its count goes on falling). A nosing
    whose other sensor moved the wrong way by more than ``trend_counts`` from the peak to the
    confirmation is the robot reversing, and is not counted.
    """

    def __init__(self, tuning: StairCounterTuning | None = None) -> None:
        self.tuning = tuning or StairCounterTuning()
        t = self.tuning
        self.front = NosingDetector(t.prominence_counts, t.median_window, t.depth_frac, t.level_frac)
        self.rear = NosingDetector(t.prominence_counts, t.median_window, t.depth_frac, t.level_frac)
        self.d2_front = SecondDifference(t.median_window)
        self.d2_rear = SecondDifference(t.median_window)
        self.count = 0
        self.pending: str | None = None
        self.tick = 0
        self.rejected = 0  # nosings taken for reversals (diagnostics)
        self._other_at_peak = {"front": 0.0, "rear": 0.0}  # the other sensor's count at my peak
        self._held: tuple[str, int] | None = None  # a nosing waiting for the reversal test
        self.fired = (False, False)  # which detectors turned down on the last update

    def reset(self) -> None:
        """Zero the count and forget the signal history."""
        for part in (self.front, self.rear, self.d2_front, self.d2_rear):
            part.reset()
        self.count = 0
        self.pending = None
        self.tick = 0
        self.rejected = 0
        self._held = None

    def credit(self, delta: int) -> None:
        """Count a step found by other means as if both sensors had crossed it."""
        self.count += delta
        self.pending = None

    def edge(self, sensor: str) -> int:
        """``sensor`` has crossed the landing edge (end of world, thesis 2.3.1): a nosing for the
        pairing like any other, so the front's edge counts +1 and the rear's confirms it."""
        (self.front if sensor == "front" else self.rear).force_passed(forget=True)
        self._held = None
        return self._nosing(sensor)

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
        self.fired = (f, r)
        fr, rr = self.front, self.rear
        if fr.hi_tick == fr.tick:
            self._other_at_peak["front"] = rr.y
        if rr.hi_tick == rr.tick:
            self._other_at_peak["rear"] = fr.y
        delta = 0
        if self._held is not None:
            delta += self._decide(fired=f or r)
        order = ("front", "rear") if fr.hi_tick <= rr.hi_tick else ("rear", "front")
        for sensor in order:
            if f if sensor == "front" else r:
                if self._held is not None:
                    delta += self._decide(fired=True)
                self._held = (sensor, self.tick)
                delta += self._decide(fired=False)
        return delta

    def _decide(self, fired: bool) -> int:
        """Judge the held nosing on the other sensor's trend since its peak: clearly the way a
        crossing moves it, count; clearly the other way, a reversal; neither, wait up to
        ``REVERSAL_WAIT_TICKS`` (or until the next nosing), then count unless it leans the wrong way."""
        assert self._held is not None
        sensor, since = self._held
        other = self.rear if sensor == "front" else self.front
        moved = other.y - self._other_at_peak[sensor]
        if self.pending is not None:
            moved = -moved  # a nosing between the sensors: the other moves away from it
        tau = self.tuning.trend_counts
        if moved <= -tau:
            self._held = None
            self.rejected += 1
            return 0
        if moved >= tau or fired or self.tick - since >= REVERSAL_WAIT_TICKS:
            self._held = None
            if moved < self.tuning.trend_accept_frac * tau:
                self.rejected += 1  # no motion seen on the other sensor: noise, not a crossing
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
