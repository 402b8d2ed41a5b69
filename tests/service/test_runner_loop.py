"""The runner: a deadline loop (not sleep-after-tick), overruns counted, every tick recorded."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.service.tickloop import TickLoop, TickStats


@dataclass
class FakeResult:
    command: ActuatorCommand
    outbox: list
    record: dict


@dataclass
class FakeController:
    slow_ticks: set[int] = field(default_factory=set)
    sleep: object = None
    steps: list[float] = field(default_factory=list)
    shut_down: bool = False

    def step(self, t, frame, inbox):
        self.steps.append(t)
        if len(self.steps) - 1 in self.slow_ticks:
            self.sleep(0.03)  # virtual-clock "work"
        return FakeResult(ActuatorCommand(linear_x_pct=10.0), [], {"events": [{"event": "tick"}]})


class FakeHardware:
    def __init__(self):
        self.writes: list[tuple[ActuatorCommand, float]] = []

    def read(self, t):
        return SensorFrame(t=t)

    def write(self, command, t):
        self.writes.append((command, t))

    def close(self):
        pass


class VirtualClock:
    """A monotonic clock the test advances; asyncio waits are real but tiny (speed up)."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def sleep(self, dt):
        self.now += dt


def test_virtual_time_ticks_are_exact_and_recorded():
    controller = FakeController()
    hardware = FakeHardware()
    records: list[dict] = []
    logs: list[dict] = []
    loop = TickLoop(controller, hardware, tick_s=0.05, speed=50.0, record=records.append, log=logs.append)
    stats = asyncio.run(loop.run(asyncio.Event(), max_ticks=40))
    assert controller.steps == [k * 0.05 for k in range(40)]
    assert [r["tick"] for r in records] == list(range(40))
    assert [w[1] for w in hardware.writes] == controller.steps
    assert len(logs) == 40 and logs[0]["event"] == "tick"
    assert stats.ticks == 40


def test_overruns_are_counted_and_deadlines_do_not_drift():
    clock = VirtualClock()
    controller = FakeController(slow_ticks={3, 7}, sleep=clock.sleep)
    loop = TickLoop(controller, FakeHardware(), tick_s=0.01, speed=1.0, clock=clock)

    async def main():
        # Advance the virtual clock as the loop waits: patch wait_for's timeout into clock time.
        real_wait_for = asyncio.wait_for

        async def fake_wait_for(aw, timeout):
            clock.sleep(timeout)
            aw.close()
            raise TimeoutError

        asyncio.wait_for = fake_wait_for
        try:
            return await loop.run(asyncio.Event(), max_ticks=12)
        finally:
            asyncio.wait_for = real_wait_for

    stats = asyncio.run(main())
    assert stats.ticks == 12
    assert stats.overruns == 2  # ticks 3 and 7 took 30 ms of a 10 ms period
    # Deadlines are t0 + k*period: after the catch-up the loop is back on the grid.
    assert abs(clock.now - 0.12) < 0.05


def test_stats_summary_and_percentiles():
    stats = TickStats()
    for k in range(100):
        stats.record((k + 1) * 1e-5, 0.0, overrun=k == 99)
    summary = stats.summary()
    assert summary["overruns"] == 1 and summary["ticks"] == 100
    # 10, 20, ..., 1000 us: by nearest rank the 50th, 90th and 99th of the hundred
    for key, us in (("p50", 500.0), ("p90", 900.0), ("p99", 990.0), ("max", 1000.0)):
        assert abs(summary["tick_us"][key] - us) < 1e-6, key
    assert sum(summary["histogram"]["counts"]) == 100


def test_stop_robot_swallows_a_dead_link():
    class Dead(FakeHardware):
        def write(self, command, t):
            self.writes.append((command, t))
            raise OSError("gone")

    dead = Dead()
    loop = TickLoop(FakeController(), dead)
    loop.stop_robot(t=1.5)  # must not raise
    assert dead.writes == [(STOP, 1.5)]  # the stop was tried on the link
