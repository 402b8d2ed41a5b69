"""One tick of signal processing: a ``SensorFrame`` in, ``Percepts`` out (ARCHITECTURE.md, "One tick").

Shared by the behaviour trees, the service and replay so the stair count, heading and end of world
are computed in one place. Never raises on missing or stale values: they are carried as ``None``
and named in ``stale``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ipd.core.calibration import gp2d12_distance_in
from ipd.core.end_of_world import EndOfWorld
from ipd.core.filters import HeadingMedian
from ipd.core.frames import ActuatorCommand, SensorFrame
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_counter import StairCounter
from ipd.core.stair_estimator import StairEstimator
from ipd.core.stair_geometry import StairParams

COUNTERS = ("estimator", "rules")  # docs/stair_counter.md: the estimator (issue 12), the rules (issue 3)

# Frame faults that name one bad sentence or frame, already counted and dropped by the driver
# ("compass:checksum", "sensor_board:lost", ...): a sample is lost, not the device. They stay in the
# frame (and so in the trace) but do not stop a climb; a device that sends nothing else goes stale.
TRANSIENT_FAULTS = frozenset({"checksum", "format", "garbage", "crc", "lost"})
# A DWT wiper beyond its calibrated stops by more than this reads a rail (a broken draw wire or
# wiper, a shorted or open lead), not a flipper: 0.25 V is about 10 deg on the 150 deg span of
# thesis 2.3.2, well clear of wiper noise and TLC545 quantisation at the stops.
DWT_RAIL_MARGIN_V = 0.25


@dataclass(frozen=True, slots=True)
class Percepts:
    t: float
    heading_deg: float | None  # compass heading after the 3-element median (thesis 2.3.3)
    pitch_deg: float | None
    track_front_deg: float | None  # flipper angles from the DWTs (frame values)
    track_rear_deg: float | None
    ir_front_in: float | None
    ir_rear_in: float | None
    d2_front: float  # the thesis's second-difference signal per sensor (plots/dot), 0.0 before warm-up
    d2_rear: float
    step_count: int  # signed count since the last reset (front-first +1, rear-first -1)
    step_event: int  # +1 / -1 / 0 counted on this tick
    end_of_world: bool  # True from the tick the landing edge was detected (descent mode) onwards
    stale: tuple[str, ...]  # devices ("ir", "dwt", "compass") older than their timeout, plus frame faults
    # Which counter made ``step_count`` ("estimator" or "rules"), and what the estimator adds
    # (docs/stair_counter.md, "Percepts for the trees"); ``None`` under the rules.
    counter: str = "rules"
    step_confidence: float | None = None  # probability that step_count is the true count
    flight_phase: str | None = None  # "before", "on_flight", "after" (the whole main track off it)
    flight_distance_in: float | None = None  # front axle past the flight's first nosing, horizontal
    flight_distance_sd_in: float | None = None


class Perception:
    """The counter, end of world and heading median, fed once a 20 Hz tick.

    ``counter``: "estimator" (the stair-position estimator, issue 12; it needs the flight, given to
    :meth:`reset`) or "rules" (issue 3's counter); ``None`` takes the profile's ``counter``. The rules
    always run (their ``d2`` is published, and they are the fallback when no flight is known).
    """

    def __init__(self, profile: PlatformProfile = ANDROS, counter: str | None = None) -> None:
        self.profile = profile
        self.counter_wanted = counter or profile.counter
        if self.counter_wanted not in COUNTERS:
            raise ValueError(f"counter must be one of {', '.join(COUNTERS)}, not {self.counter_wanted!r}")
        self.counter_used = "rules"
        self.fallback: str | None = None  # why the estimator was wanted but not used
        self.estimator = StairEstimator(profile) if self.counter_wanted == "estimator" else None
        self._est_count = 0
        tuning = profile.stair_counter
        self.counter = StairCounter(tuning, profile.gp2d12)
        self.eow = EndOfWorld(tuning.eow_jump_in, tuning.median_window)
        self.eow_rear = EndOfWorld(tuning.eow_jump_in, tuning.median_window)  # pairs the edge
        self.heading = HeadingMedian(profile.heading_median_window)
        self._heading: float | None = None
        self.mode: str | None = None
        self._base = 0
        self._rear_edge_due = False

    def reset(
        self,
        mode: Literal["ascend", "descend"] | None = None,
        stairs: StairParams | None = None,
        start: Literal["approach", "on_flight"] = "approach",
    ) -> None:
        """Zero the count; "descend" arms end of world so the landing edge counts as step 1.

        ``stairs``: the flight (Set Behavior's rise, run, steps), which the estimator needs; without
        it (or without a mode) the rules count and ``fallback`` says why.
        """
        self.mode = mode
        self.counter_used, self.fallback, self._est_count = "rules", None, 0
        if self.estimator is not None:
            if mode is None or stairs is None:
                self.fallback = "the estimator needs the flight (rise, run, steps) and a direction"
            elif stairs.steps < 1 or not stairs.rise_in > 0 or not stairs.run_in > 0:
                self.fallback = f"the estimator needs a flight of >= 1 step with rise, run > 0, not {stairs}"
            else:
                self.estimator.reset(stairs, mode, start)
                self.counter_used = "estimator"
        self._base = self.counter.count
        self._rear_edge_due = False
        self.counter.downhill = {"descend": 1, "ascend": -1}.get(mode or "")  # rule 8
        for eow in (self.eow, self.eow_rear):
            if mode == "descend":
                eow.arm()
            else:
                eow.disarm()
                eow.detected = False

    def update(
        self, frame: SensorFrame, drive_sign: int | None = None, drive_pct: float | None = None
    ) -> Percepts:
        """One tick. ``drive_sign``: the sign of the drive last commanded (+1 forward, -1 back, 0
        stopped), a hint the stair counter uses to tell a tread seen by a level beam from a stop
        (docs/stair_counter.md, rule 5); ``None`` counts from the signal alone. ``drive_pct``: that
        command's propulsive linear X in percent, the estimator's odometry (``None``: the estimator
        takes the speed as unknown)."""
        p = self.profile
        faults = [f for f in frame.faults if f.rpartition(":")[2] not in TRANSIENT_FAULTS]
        faults += _dwt_rails(frame, p)
        stale = [
            name
            for name, age, limit in (
                ("ir", frame.ir_age_s, p.ir_timeout_s),
                ("dwt", frame.dwt_age_s, p.dwt_timeout_s),
                ("compass", frame.compass_age_s, p.compass_timeout_s),
            )
            if not age <= limit
        ]
        ir_f, ir_r = frame.ir_front_in, frame.ir_rear_in
        if frame.ir_fresh:
            fa, ra = frame.ir_front_adc, frame.ir_rear_adc
            if ir_f is None and fa is not None:
                ir_f = gp2d12_distance_in(fa, p.gp2d12)
            if ir_r is None and ra is not None:
                ir_r = gp2d12_distance_in(ra, p.gp2d12)
            event = self.counter.update(fa, ra, drive_sign, frame.pitch_deg)
            edge = self.eow.update(ir_f)
            edge_rear = self.eow_rear.update(ir_r)
            event = self._descent(event, edge, edge_rear)
        else:
            event = 0
        est = None
        if self.counter_used == "estimator" and self.estimator is not None:
            fresh = frame.ir_fresh
            est = self.estimator.update(
                frame.t,
                frame.ir_front_adc if fresh else None,
                frame.ir_rear_adc if fresh else None,
                drive_pct,
                frame.pitch_deg if frame.compass_fresh else None,
                (None, None) if "dwt" in stale else (frame.track_front_deg, frame.track_rear_deg),
            )
            event, self._est_count = est.count - self._est_count, est.count
        if frame.compass_fresh and frame.heading_deg is not None:
            h = self.heading.update(frame.heading_deg)
            if h is not None:
                self._heading = h
        return Percepts(
            t=frame.t,
            heading_deg=self._heading if frame.heading_deg is not None else None,
            pitch_deg=frame.pitch_deg,
            track_front_deg=frame.track_front_deg,
            track_rear_deg=frame.track_rear_deg,
            ir_front_in=ir_f,
            ir_rear_in=ir_r,
            d2_front=self.counter.d2_front.value,
            d2_rear=self.counter.d2_rear.value,
            step_count=self.counter.count - self._base if est is None else est.count,
            step_event=event,
            # Descending, the landing edge is nosing 1: the estimator has passed it once it counts 1.
            end_of_world=self.eow.detected if est is None else (self.mode == "descend" and est.count >= 1),
            stale=tuple(stale + faults),
            counter=self.counter_used,
            step_confidence=None if est is None else est.confidence,
            flight_phase=None if est is None else est.phase,
            flight_distance_in=None if est is None else est.flight_distance_in,
            flight_distance_sd_in=None if est is None else est.flight_distance_sd_in,
        )

    def _descent(self, event: int, edge: bool, edge_rear: bool) -> int:
        """In descent the level landing counts nothing until the edge; the edge is step 1.

        Each sensor's jump at the landing edge is that sensor's crossing of it, fed to the counter's
        pairing like any nosing: the front's counts +1, the rear's (a tick or so later) confirms it,
        so the rear's view of the edge cannot count -1.
        """
        if self.mode != "descend":
            return event
        if not self.eow.detected:
            self._base += event  # nothing on the landing is a stair
            self.counter.pending = None
            return 0
        if edge:
            self._base += event  # the detectors' own view of the edge is the edge
            self.counter.pending = None
            event = self.counter.edge("front")
            self._rear_edge_due = True
        elif self._rear_edge_due:
            # The landing edge is between the sensors: the robot stops here and lowers its flippers
            # (thesis 3.2.7), pitching in place, which sweeps the front beam; a turn of the reading
            # now is that sweep, not a nosing. Only the rear's own crossing of the edge counts.
            self._base += event
            self.counter.pending = "front"
            event = 0
        if self._rear_edge_due and (edge_rear or self.counter.fired[1]):
            self._rear_edge_due = False
            event += self.counter.edge("rear")
            self.counter.front.force_passed(forget=True)  # the front starts afresh on the flight
        return event


def drive_sign(command: ActuatorCommand) -> int:
    """+1 / -1 / 0: the sign of a command's drive, the hint :meth:`Perception.update` takes."""
    x = command.linear_x_pct
    return (x > 0) - (x < 0)


def _dwt_rails(frame: SensorFrame, p: PlatformProfile) -> list[str]:
    """``dwt_front:rail`` / ``dwt_rear:rail`` for a DWT voltage outside its calibrated span."""
    out = []
    for name, volts, cal in (
        ("dwt_front", frame.dwt_front_v, p.dwt_front),
        ("dwt_rear", frame.dwt_rear_v, p.dwt_rear),
    ):
        margin = DWT_RAIL_MARGIN_V
        if volts is not None and not cal.v_low - margin <= volts <= cal.v_high + margin:
            out.append(f"{name}:rail")
    return out
