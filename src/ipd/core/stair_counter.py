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
A beam off the stair line sees a nosing as a drop-off (rule 5), and a rear-first nosing counts
only when the front repeats it at the same distance (rule 6). With the drive hint, on a descent
driven forward the robot can only go down the stairs (gravity slips downhill only), so the pairing
is one-way and a beam sweeping back over a nosing as the chassis tips is not a step back (rule 8),
and a plateau then a slow ramp (a tilted beam sweeping a riser) is a nosing crossed (rule 5b).
In that one-way mode a lead turn while the compass pitch jumps is a sweep (rule 10).
See docs/stair_counter.md for the
rules against the thesis and the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

from ipd.core.filters import FirstDifference, MedianFilter
from ipd.core.profile import GP2D12Calibration, StairCounterTuning

REVERSAL_WAIT_TICKS = 4  # how long a nosing may wait for the other sensor's trend (0.2 s)
LAG_TICKS = 4  # commanded motion reaches the tracks up to 0.2 s late (thesis 2.2, 5 Hz link)
DROP_RAMP_TICKS = 10  # rule 5 with the drive hint: a riser swept by a tilted beam, 0.5 s
TOUCH_TICKS = 20  # rule 9: a touched nosing is re-crossed within 1 s of the reversal or not at all
SWEEP_TICKS = 2  # rule 8: peaks closer than this on both sensors are one sweep, not a crossing
DROP_KINK = 4.0  # rule 5: the drop's rate is at least this many times the plateau's (a corner)
PITCH_SWEEP_DEG = 4.0  # rule 10: the compass pitch moving more than this around a turn: a sweep
PITCH_TICKS = 3  # rule 10: ... within this many ticks either side of the turn's peak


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
        "_cal",
        "_d_prev",
        "_down",
        "_median",
        "_plateau_age",
        "_plateau_d",
        "_plateau_moving",
        "_plateau_slope",
        "_recent",
        "_run_d0",
        "_state",
        "_steady",
        "_y_prev",
        "base",
        "depth_frac",
        "drop_age",
        "drop_in",
        "drop_steady",
        "dropped",
        "gated",
        "hi",
        "hi_tick",
        "level",
        "level_frac",
        "lo",
        "peak",
        "peak_tick",
        "prominence",
        "swing",
        "tick",
        "y",
    )

    def __init__(
        self,
        prominence: float,
        median_window: int = 3,
        depth_frac: float = 0.0,
        level_frac: float = 0.6,
        drop_in: float = 0.0,
        drop_steady: int = 3,
        calibration: GP2D12Calibration | None = None,
    ) -> None:
        self.prominence = prominence
        self.depth_frac = depth_frac
        self.level_frac = level_frac
        self.drop_in = drop_in  # 0: the drop-off rule is off
        self.drop_steady = drop_steady
        self._cal = calibration or GP2D12Calibration()
        self._median = MedianFilter(median_window)
        self.reset()

    def reset(self) -> None:
        self._median.reset()
        self._state: str | None = None
        self._down = False  # rule 5b: the last update was driven downhill
        self.hi = self.lo = self.base = 0.0
        self.hi_tick = 0
        self.tick = 0
        self.y = 0.0
        self.peak = 0.0  # the count at the last nosing's maximum
        self.peak_tick = 0  # and its tick
        self.dropped = False  # the last True of update was a drop-off (rule 5), not a V
        self.drop_age = 0  # and how many samples before it the plateau ended (its ramp began)
        self.gated = False  # the last update turned down but the geometry gate (rule 2) rejected it
        self.swing: float | None = None
        self.level: float | None = None
        self._forget_plateau()

    def _forget_plateau(self) -> None:
        self._steady = 0  # consecutive steady filtered samples (a level beam over a tread, or a stop)
        self._plateau_d: float | None = None  # the distance of the last plateau
        self._plateau_age = 0  # samples since that plateau ended
        self._y_prev: float | None = None
        self._plateau_moving = False
        self._plateau_slope = 0.0
        self._run_d0 = self._d_prev = 0.0
        self._recent: list[float] = []  # rule 5b: the last drop_steady + 1 distances

    @property
    def state(self) -> str | None:
        return self._state

    def update(self, count: float, moving_ticks: int = 0, downhill: bool = False) -> bool:
        """One sample; ``moving_ticks``: how long the robot has been commanded to move (0: no hint);
        ``downhill``: the drive hint says the robot is driven down the stairs (rule 8's one-way mode),
        so a plateau then a ramp is a tread then its nosing (rule 5b)."""
        self.tick += 1
        self.gated = False
        y = self._median.update(count)
        if y is None:
            return False
        self.y = y
        p = self.prominence
        self._down = downhill
        self.dropped = self.drop_in > 0.0 and self._drop_off(y, moving_ticks, downhill)
        if self.dropped:
            return True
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

    def _drop_off(self, y: float, moving_ticks: int, downhill: bool = False) -> bool:
        """Rule 5 (docs/stair_counter.md): a beam off the stair line sees a nosing as a drop-off.

        Over a tread, the reading of a beam that does not ride the stair line (the chassis carried
        level, or nearly, on its flippers) is steady; past the nosing it falls onto the riser and
        the next tread, up to a rise further: the distance jumps (level beam) or ramps steeply (a
        beam tilted by a few degrees sweeps down the riser at cot(tilt) times the travel). A rise
        in distance of at least ``drop_in`` within ``window`` samples of the end of a plateau of at
        least ``drop_steady`` steady samples is a nosing crossed, whatever the trigger's state.

        Without a hint the window is 2 samples (a jump): on the flight's V the distance changes by
        at most ~1.4 in a sample (10.4 in/s, a riser seen at beta = 26.6 deg, a 68 ms gap between
        the sensor's updates), and a robot resuming after a stop must first accelerate. A steep
        ramp needs more samples, and a plateau then falling is also what a stop on a V flank
        followed by a restart looks like; the controller's hint tells them apart: a plateau while
        the robot has been commanded to move for longer than the actuation lag is a tread, not a
        stop, and the window widens to ``DROP_RAMP_TICKS``.

        Rule 5b: driven downhill (``downhill``), the plateau is the tread the beam has just seen, not
        the last steady samples: a beam tilted 11-21 deg sweeps the riser at ~0.5 in a sample, which
        passes the sample-to-sample steadiness test, so without this the ramp's own samples would
        re-anchor the plateau part-way up and the rise from the tread never reach ``drop_in``. So a
        steady run is a plateau only if its last ``drop_steady`` + 1 samples also span no more than
        the steadiness bound (0.75 in): a ramp's samples neither anchor a plateau nor end one.
        """
        d = self._cal.scale * max(y, 1.0) ** self._cal.exponent
        fired = False
        if self._y_prev is not None:
            # steady: within the noise in counts, and in inches (far away a count is 0.5 in)
            if (
                abs(y - self._y_prev) <= 0.5 * self.prominence
                and abs(d - self._d_prev) <= 0.25 * self.drop_in
            ):
                if self._steady == 0:
                    self._run_d0 = self._d_prev
                self._steady += 1
            else:
                self._steady = 0
            if self._plateau_d is not None:
                self._plateau_age += 1
            self._recent = [*self._recent[-self.drop_steady :], d]
            # rule 5b: driven downhill, only a flat run (span within the steadiness bound) is a tread
            bound = 0.25 * self.drop_in
            sloped = downhill and (
                max(self._recent) - min(self._recent) > bound
                or (self._plateau_d is not None and d - self._plateau_d > bound)  # the ramp goes on
            )
            if self._steady >= self.drop_steady and not sloped:
                self._plateau_d, self._plateau_age = d, 0
                self._plateau_slope = abs(d - self._run_d0) / self._steady
                self._plateau_moving = moving_ticks >= self.drop_steady + LAG_TICKS
            elif self._plateau_d is not None:
                rise, age = d - self._plateau_d, self._plateau_age
                window = DROP_RAMP_TICKS if self._plateau_moving else 2
                if rise >= self.drop_in and rise >= DROP_KINK * self._plateau_slope * age:
                    fired = True  # unambiguous even at start-up: a plateau, then >= drop_in
                    self.drop_age = age
                    self._state, self.lo, self.base = "falling", y, y
                    self._plateau_d = None
                elif age >= window:
                    self._plateau_d = None
        self._y_prev, self._d_prev = y, d
        return fired

    def force_passed(self, forget: bool = False) -> None:
        """This sensor has just crossed a nosing found by other means (the landing edge). The
        landing reading does not seed the nosing level: a descent on lowered flippers may ride the
        first steps well above the stair line (the simulator's protocol-2 descent sees them 8-9 in
        away at 4 in sensor height), so the level is learned from the flight's own nosings;
        ``forget`` drops what was learned before (turns of the reading on the landing)."""
        self._state, self.lo, self.base = "falling", self.y, self.y
        self._plateau_d = None  # that crossing's jump is not another drop-off
        self._steady = 0
        if forget:
            self.level = self.swing = None

    def _turn_down(self, y: float) -> bool:
        hi, depth = self.hi, self.hi - self.base
        self.peak, self.peak_tick = hi, self.hi_tick
        self._state, self.lo = "falling", y
        plateau, self._plateau_d = self._plateau_d, None
        if (
            self.swing is not None
            and self.level is not None
            and (depth < self.depth_frac * self.swing or hi < self.level - self.level_frac * self.swing)
        ):
            self.gated = True
            if self._down:
                # rule 5b: not a nosing by the V, so the tread before it still stands for rule 5
                self._plateau_d = plateau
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

    def __init__(
        self,
        tuning: StairCounterTuning | None = None,
        calibration: GP2D12Calibration | None = None,
        downhill: int | None = None,
    ) -> None:
        self.tuning = tuning or StairCounterTuning()
        t = self.tuning
        self.front, self.rear = (
            NosingDetector(
                t.prominence_counts,
                t.median_window,
                t.depth_frac,
                t.level_frac,
                t.drop_in,
                t.drop_steady_ticks,
                calibration,
            )
            for _ in range(2)
        )
        self.d2_front = SecondDifference(t.median_window)
        self.d2_rear = SecondDifference(t.median_window)
        self.count = 0
        self.pending: str | None = None
        self.tick = 0
        self.moving_ticks = 0  # ticks the robot has been commanded to move (the drive hint)
        # Rule 8: +1 if moving forward is going down the stairs (a descent), -1 if backward is
        # (an ascent), None if unknown (a logged trace); given here or set by ``Perception.reset``.
        self.downhill: int | None = downhill
        self._uphill_ticks = 0  # ticks since the drive was last commanded uphill (with the hint)
        self.rejected = 0  # nosings taken for reversals (diagnostics)
        self._other_at_peak = {"front": 0.0, "rear": 0.0}  # the other sensor's count at my peak
        # rule 9: how far the other sensor had fallen below its own maximum at my peak
        self._other_dip_at_peak = {"front": 0.0, "rear": 0.0}
        self._touch: tuple[str, int] | None = None  # rule 9: a sensor whose next turn is a re-crossing back
        self._held: tuple[str, int] | None = None  # a nosing waiting for the reversal test
        self._rear_first: tuple[float | None] | None = None  # an unconfirmed rear-first nosing's peak
        self._lead_gated: int | None = None  # rule 8: the peak tick of the lead's gated turn
        self._confirmed_tick = -(10**9)  # rule 5b: when the trailing sensor last closed a step
        self._pitch: list[tuple[int, float]] = []  # rule 10: (tick, compass pitch) of recent ticks
        self._cal = calibration or GP2D12Calibration()
        self.fired = (False, False)  # which detectors turned down on the last update

    def reset(self) -> None:
        """Zero the count and forget the signal history."""
        for part in (self.front, self.rear, self.d2_front, self.d2_rear):
            part.reset()
        self.count = 0
        self.pending = None
        self.tick = 0
        self.moving_ticks = 0
        self._uphill_ticks = 0
        self.rejected = 0
        self._held = None
        self._rear_first = None
        self._lead_gated = None
        self._touch = None
        self._confirmed_tick = -(10**9)
        self._pitch = []

    def edge(self, sensor: str) -> int:
        """``sensor`` has crossed the landing edge (end of world, thesis 2.3.1): a nosing for the
        pairing like any other, so the front's edge counts +1 and the rear's confirms it."""
        (self.front if sensor == "front" else self.rear).force_passed(forget=True)
        self._held = None
        self._touch = None
        self._rear_first = None
        self._lead_gated = None
        return self._nosing(sensor)

    def update(
        self,
        front_count: float | None,
        rear_count: float | None,
        drive_sign: int | None = None,
        pitch_deg: float | None = None,
    ) -> int:
        """Feed one 20 Hz sample of each sensor (``None``: no new sample); returns +1/-1/0.

        ``drive_sign``: the sign of the drive the controller commands (+1, -1, 0), an optional hint;
        ``None`` (a logged trace, ``ipd stairs``) counts from the signal alone."""
        self.tick += 1
        if pitch_deg is not None:
            self._pitch.append((self.tick, pitch_deg))
            if len(self._pitch) > 4 * PITCH_TICKS + 8:
                del self._pitch[0]
        if drive_sign is None:
            self.moving_ticks = 0
        elif drive_sign:
            self.moving_ticks += 1
        else:
            self.moving_ticks = 0
        known = self._known_direction(drive_sign)
        down = bool(known) and drive_sign == self.downhill  # rule 5b: driven down the stairs
        f = r = False
        if front_count is not None:
            self.d2_front.update(front_count)
            f = self.front.update(front_count, self.moving_ticks, down)
        if rear_count is not None:
            self.d2_rear.update(rear_count)
            r = self.rear.update(rear_count, self.moving_ticks, down)
        self.fired = (f, r)
        fr, rr = self.front, self.rear
        if fr.hi_tick == fr.tick:
            self._other_at_peak["front"] = rr.y
            self._other_dip_at_peak["front"] = rr.hi - rr.y if rr.state == "rising" else 0.0
        if rr.hi_tick == rr.tick:
            self._other_at_peak["rear"] = fr.y
            self._other_dip_at_peak["rear"] = fr.hi - fr.y if fr.state == "rising" else 0.0
        if known:
            return self._one_way(f, r, known)
        delta = 0
        if self._held is not None:
            delta += self._decide(fired=f or r)
        order = ("front", "rear") if fr.hi_tick <= rr.hi_tick else ("rear", "front")
        for sensor in order:
            if f if sensor == "front" else r:
                if self._held is not None:
                    delta += self._decide(fired=True)
                det = fr if sensor == "front" else rr
                if det.dropped:
                    delta += self._nosing(sensor)  # a drop-off (>= a rise: no reversal nor noise)
                    continue
                if self._touch is not None and self.tick - self._touch[1] > TOUCH_TICKS:
                    self._touch = None
                if self._touch is not None and self._touch[0] == sensor:
                    self._touch = None  # rule 9: its re-crossing back over the nosing it touched
                    self.rejected += 1
                    continue
                if self._rear_first is not None:
                    # A rear-first nosing's confirmation, judged by its distance in _nosing (rule 6);
                    # at the rear's distance it must also pass the trend test with the nosing
                    # between the sensors (rule 9: else the front turned back short of it).
                    if sensor == "front" and self._same_nosing():
                        self._held = (sensor, self.tick)
                        delta += self._decide(fired=False)
                    else:
                        delta += self._nosing(sensor)
                    continue
                other = "rear" if sensor == "front" else "front"
                odet = rr if sensor == "front" else fr
                if (
                    self.pending is None
                    and self._other_dip_at_peak[sensor] >= self.tuning.trend_counts
                    and odet.y - self._other_at_peak[sensor] >= self.tuning.trend_counts
                    and odet.state == "rising"
                ):
                    # rule 9: the other sensor had already passed a maximum (crossed a nosing it
                    # has not confirmed) when this one peaked, and has come back towards it since:
                    # both turned at once, so this turn is the robot going back
                    self._touch = (other, self.tick)
                    self.rejected += 1
                    continue
                self._held = (sensor, self.tick)
                delta += self._decide(fired=False)
        return delta

    def _known_direction(self, drive_sign: int | None) -> int:
        """Rule 8: the one direction the robot can be moving in, or 0 if it could be either.

        Gravity only pulls the robot down the stairs (a slip); only its tracks take it up. So while
        the drive has not been commanded uphill for longer than the actuation lag, the robot is
        going downhill or standing, whatever the readings do."""
        if drive_sign is None or self.downhill is None:
            self._uphill_ticks = 0
            return 0
        if drive_sign == -self.downhill:
            self._uphill_ticks = 0
        else:
            self._uphill_ticks += 1
        return self.downhill if self._uphill_ticks > LAG_TICKS else 0

    def _one_way(self, f: bool, r: bool, direction: int) -> int:
        """Rule 8's pairing when the robot can only be moving ``direction`` (+1 forward).

        Every nosing is crossed that way, leading sensor first, so no turn is a reversal and the
        trend test (rule 4) and the rear-first wait (rule 6) have nothing to tell apart. The leading
        sensor's nosing counts (``direction``) and waits for the trailing sensor's to confirm it;
        the leading sensor turning again before that is its beam sweeping back over the same nosing
        as the chassis pitches (the tip over a nosing on the flippers), not a step back; the
        trailing sensor's nosing with none pending is a crossing the leading one missed (its turn
        lost in that sweep, or rejected by the gate), counted late rather than lost."""
        lead, trail = ("front", "rear") if direction > 0 else ("rear", "front")
        fired = {"front": f, "rear": r}
        if self._held is not None:  # a nosing judged before the direction was known
            fired[self._held[0]] = True
            self._held = None
        self._rear_first = None
        gated = {"front": self.front.gated, "rear": self.rear.gated}
        delta = 0
        lead_gated_before = self._lead_gated
        for sensor in (lead, trail):
            if sensor == lead:
                lead_det, trail_det = (self.front, self.rear) if lead == "front" else (self.rear, self.front)
                if (
                    fired[lead]
                    and not lead_det.dropped  # a drop-off (rule 5) has no peak to compare
                    and abs(lead_det.peak_tick - trail_det.peak_tick) < SWEEP_TICKS
                ):
                    pass  # both beams peaked together: the chassis pitching, not a translation
                elif (
                    fired[lead] and lead_det.dropped and self.tick - lead_det.drop_age <= self._confirmed_tick
                ):
                    pass  # rule 5b: its ramp began before the trail closed the step: that nosing
                elif fired[lead] and self._pitching(self._turn_tick(lead_det)):
                    if self.pending is None:  # rule 10: swept by the chassis rotating
                        self._lead_gated = self._turn_tick(lead_det)
                elif fired[lead] and self.pending != lead:
                    self.pending = lead
                    delta += direction
                elif gated[lead] and self.pending is None:
                    self._lead_gated = (self.front if lead == "front" else self.rear).peak_tick
            elif fired[trail] or gated[trail]:
                trail_peak = (self.front if trail == "front" else self.rear).peak_tick
                if self.pending == lead:
                    self.pending = None
                    self._confirmed_tick = self.tick
                elif lead_gated_before is not None and trail_peak >= lead_gated_before + SWEEP_TICKS:
                    delta += direction
                    self._confirmed_tick = self.tick
                self._lead_gated = None
        self.count += delta
        return delta

    def _turn_tick(self, det: NosingDetector) -> int:
        """The tick a detector's last nosing happened: its peak, or now for a drop-off."""
        return self.tick if det.dropped else det.peak_tick

    def _pitching(self, peak_tick: int) -> bool:
        """Rule 10: the compass pitch moved more than ``PITCH_SWEEP_DEG`` within ``PITCH_TICKS`` of
        ``peak_tick`` (up to now): both beams swept by the chassis rotating, not a translation."""
        near = [p for t, p in self._pitch if peak_tick - PITCH_TICKS <= t <= peak_tick + PITCH_TICKS]
        return len(near) >= 2 and max(near) - min(near) > PITCH_SWEEP_DEG

    def _decide(self, fired: bool) -> int:
        """Judge the held nosing on the other sensor's trend since its peak: clearly the way a
        crossing moves it, count; clearly the other way, a reversal; neither, wait up to
        ``REVERSAL_WAIT_TICKS`` (or until the next nosing), then count unless it leans the wrong way."""
        assert self._held is not None
        sensor, since = self._held
        other = self.rear if sensor == "front" else self.front
        moved = other.y - self._other_at_peak[sensor]
        if self.pending is not None or self._rear_first is not None:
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

    def _peak_in(self, sensor: str) -> float | None:
        """The distance at which ``sensor``'s last nosing peaked (None for a drop-off)."""
        det = self.front if sensor == "front" else self.rear
        if det.dropped:
            return None
        return self._cal.scale * max(det.peak, 1.0) ** self._cal.exponent

    def _same_nosing(self) -> bool:
        """Rule 6's test: the front's last nosing peaked at the held rear-first nosing's distance."""
        assert self._rear_first is not None
        (held,) = self._rear_first
        peak = self._peak_in("front")
        return held is None or peak is None or abs(peak - held) <= max(1.0, 0.15 * held)

    def _nosing(self, sensor: str) -> int:
        """Rule 3 (pairing) and rule 6 (a rear-first nosing waits for the front's)."""
        if self.pending is None and self._rear_first is not None:
            (held,), self._rear_first = self._rear_first, None
            if sensor == "rear":
                return 0  # the rear went back over what it alone had seen: nothing happened
            peak = self._peak_in("front")
            if held is None or peak is None or abs(peak - held) <= max(1.0, 0.15 * held):
                self.count -= 1  # the same nosing seen by the front: the robot moved back over it
                return -1
            # The front's nosing is not the rear's (another distance): the rear's turn was the
            # beams sweeping as the chassis pitched; the front's nosing counts on its own.
        if self.pending is None and sensor == "rear":
            self._rear_first = (self._peak_in("rear"),)
            return 0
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
