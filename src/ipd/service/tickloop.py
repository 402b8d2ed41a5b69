"""The 20 Hz runner: the I/O around the pure :class:`~ipd.service.controller.Controller`.

One tick (ARCHITECTURE.md): read the hardware, hand the controller the datagrams queued since the
last tick, write its command to the actuators, send its replies, record the trace line, log its
events. Ticks run on a monotonic deadline, ``t0 + k * period`` (not sleep-after-tick), so a slow
tick does not shift the ones after it; a tick that ends after the next deadline is an overrun.

Two clocks: on real hardware the controller's ``t`` is monotonic seconds since start; in
simulation it is virtual, exactly ``k * tick_s``, and the wall-clock deadlines are divided by
``speed``, so ``--speed 20`` runs the same 20 Hz loop 20 times faster than real time.
"""

from __future__ import annotations

import asyncio
import bisect
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.hardware.base import Hardware
from ipd.service.tick_record import tick_line

# Tick-duration histogram bucket upper bounds, seconds (Prometheus style, +Inf implied).
BUCKETS_S: tuple[float, ...] = (
    0.0001,
    0.00025,
    0.0005,
    0.001,
    0.002,
    0.005,
    0.01,
    0.02,
    0.05,
    0.1,
    0.25,
)


class Stepper(Protocol):
    """What the runner drives: :class:`ipd.service.controller.Controller`."""

    def step(self, t: float, frame: SensorFrame, inbox: Sequence[Any]) -> Any: ...

    @property
    def shut_down(self) -> bool: ...


@dataclass
class TickStats:
    """Overruns and the distribution of tick durations (compute time of one tick)."""

    ticks: int = 0
    overruns: int = 0  # ticks whose own compute took longer than the period
    late_ticks: int = 0  # ticks that started more than a period after their deadline
    skipped_deadlines: int = 0
    bucket_counts: list[int] = field(default_factory=lambda: [0] * (len(BUCKETS_S) + 1))
    duration_sum_s: float = 0.0
    duration_max_s: float = 0.0
    lateness_max_s: float = 0.0
    recent: deque[float] = field(default_factory=lambda: deque(maxlen=100_000))
    recent_lateness: deque[float] = field(default_factory=lambda: deque(maxlen=100_000))

    def record(self, duration_s: float, lateness_s: float, overrun: bool) -> None:
        self.ticks += 1
        self.overruns += int(overrun)
        self.bucket_counts[bisect.bisect_left(BUCKETS_S, duration_s)] += 1
        self.duration_sum_s += duration_s
        self.duration_max_s = max(self.duration_max_s, duration_s)
        self.lateness_max_s = max(self.lateness_max_s, lateness_s)
        self.recent.append(duration_s)
        self.recent_lateness.append(lateness_s)

    def percentile_s(self, q: float, lateness: bool = False) -> float:
        """The q-th percentile (0-100) of the recent durations (or lateness), nearest rank."""
        data = sorted(self.recent_lateness if lateness else self.recent)
        if not data:
            return math.nan
        rank = max(0, min(len(data) - 1, math.ceil(q / 100 * len(data)) - 1))
        return data[rank]

    def summary(self) -> dict[str, Any]:
        us = 1e6
        return {
            "ticks": self.ticks,
            "overruns": self.overruns,
            "late_ticks": self.late_ticks,
            "skipped_deadlines": self.skipped_deadlines,
            "tick_us": {
                "p50": self.percentile_s(50) * us,
                "p90": self.percentile_s(90) * us,
                "p99": self.percentile_s(99) * us,
                "max": self.duration_max_s * us,
                "mean": (self.duration_sum_s / self.ticks * us) if self.ticks else math.nan,
            },
            "lateness_us": {
                "p50": self.percentile_s(50, True) * us,
                "p99": self.percentile_s(99, True) * us,
                "max": self.lateness_max_s * us,
            },
            "histogram": {
                "le_s": [*BUCKETS_S, "+Inf"],
                "counts": list(self.bucket_counts),
            },
        }


class TickLoop:
    """One tick of I/O around the controller, and the deadline loop that repeats it."""

    def __init__(
        self,
        controller: Stepper,
        hardware: Hardware,
        *,
        tick_s: float = 0.05,
        virtual_time: bool = True,
        speed: float = 1.0,
        drain: Callable[[], list[Any]] = list,
        send: Callable[[Any], None] = lambda out: None,
        record: Callable[[dict[str, Any]], None] | None = None,
        log: Callable[[dict[str, Any]], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if speed <= 0:
            raise ValueError("speed must be positive")
        self.controller = controller
        self.hardware = hardware
        self.tick_s = tick_s
        self.virtual_time = virtual_time
        self.speed = speed
        self.drain = drain
        self.send = send
        self.record = record
        self.log = log
        self.clock = clock
        self.stats = TickStats()
        self.k = 0
        self.t = 0.0
        self._wall0: float | None = None
        self.last_command: ActuatorCommand = STOP

    # The time base of the controller, also used to stamp datagrams as they arrive.
    def now(self) -> float:
        if self._wall0 is None:
            return 0.0
        return (self.clock() - self._wall0) * (self.speed if self.virtual_time else 1.0)

    def tick(self, t: float) -> Any:
        """Tick ``k`` at controller time ``t``: read, step, write, send, record, log; then ``k += 1``.

        The one tick of every closed loop: :meth:`run` calls it on the deadline, a virtual-clock run
        (``ipd.service.closed_loop``) calls it back to back."""
        self.t = t
        frame = self.hardware.read(t)
        inbox = self.drain()
        result = self.controller.step(t, frame, inbox)
        self.hardware.write(result.command, t)
        self.last_command = result.command
        for out in result.outbox:
            self.send(out)
        if self.record is not None:
            self.record(tick_line(self.k, t, frame, inbox, result))
        if self.log is not None:
            for event in result.record.get("events", ()):
                self.log({"t": t, **event})
        self.k += 1
        return result

    async def run(self, stop: asyncio.Event, max_ticks: int | None = None) -> TickStats:
        """Tick on the deadline until ``stop`` is set, the controller shuts down, or ``max_ticks``."""
        period_wall = self.tick_s / (self.speed if self.virtual_time else 1.0)
        self._wall0 = wall0 = self.clock()
        k0 = 0  # deadlines restart from here after falling far behind
        while not stop.is_set() and (max_ticks is None or self.k < max_ticks):
            deadline = wall0 + (self.k - k0) * period_wall
            delay = deadline - self.clock()
            if delay > 0:
                try:
                    await asyncio.wait_for(stop.wait(), timeout=delay)
                    break
                except TimeoutError:
                    pass
            else:
                await asyncio.sleep(0)  # let the datagram side run even when behind
            start = self.clock()
            self.tick(self.k * self.tick_s if self.virtual_time else start - self._wall0)
            end = self.clock()
            next_deadline = deadline + period_wall
            lateness = max(0.0, start - deadline)
            self.stats.late_ticks += int(lateness > period_wall)
            self.stats.record(end - start, lateness, end - start > period_wall)
            if end > next_deadline + 5 * period_wall:
                # Far behind (the machine stalled): resynchronise rather than burst-tick to catch up.
                self.stats.skipped_deadlines += int((end - next_deadline) / period_wall)
                wall0, k0 = end, self.k
            if self.controller.shut_down:
                break
        return self.stats

    def stop_robot(self, t: float | None = None) -> None:
        """Command a stop now (signal, shutdown, crash path); never raises."""
        try:
            self.hardware.write(STOP, self.t if t is None else t)
            self.last_command = STOP
        except Exception:  # a dying link must not stop the process from exiting
            pass
