"""Benchmark of the 20 Hz runner in real time: overruns, tick-duration and lateness percentiles.

The whole controller (decode, lifecycle, perception, tree) runs on the simulated robot on the real
deadline loop of ``ipd.service.tickloop.TickLoop`` for N minutes of wall time (speed 1: the service's real
timing). It is kept busy: whenever the IPD is idle, a fresh simulated world is placed for the next
direction and a Set Behavior (alternating ascend and descend, each on a flight not seen for 36
starts, so the stair-position estimator's flight model is built for every one) arrives as a JAUS
datagram, through the service's ``DatagramQueue``, which has the model built off the tick
(``Controller.preparation``, ``off_the_tick``) before the tick that starts the behaviour; a Query
Component Status arrives every tick, so every tick decodes and answers a message.
Everything a behaviour start needs is imported with the controller (nothing is imported inside a
tick); ``start_tick_ms``: the wall time of ``Controller.step`` on the ticks a behaviour started on,
``start_tick_cpu_ms`` its thread CPU time there; ``step_cpu_ms``: its thread CPU time on every tick
(on a shared machine the wall figures include waiting for a core).

    .venv/bin/python tools/bench_runner.py --minutes 5
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import json
import os
import platform
import sys
import time
from dataclasses import replace

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.controller import Controller, Inbound
from ipd.service.server import DatagramQueue, off_the_tick
from ipd.service.tickloop import TickLoop

OCU = jc.Address(2, 1, 40, 1)
IPD = jc.Address(1, 1, 99, 1)
# 3 x 4 x 3 = 36 flights, cycled: more than the flight-model cache holds, so every start builds one.
FLIGHTS = [StairParams(r, u, n, 0.0) for n in (10, 11, 12) for u in (9, 10, 11, 12) for r in (6, 7, 8)]


class CyclingWorld:
    """Hardware that re-places a simulated robot for each new behaviour; frames keep the loop's t."""

    def __init__(self) -> None:
        self.robot: SimulatedRobot | None = None
        self.t0 = 0.0
        self.direction = "descend"
        self.behaviours = 0

    def place(self, t: float) -> str:
        self.direction = "ascend" if self.direction == "descend" else "descend"
        self.flight = FLIGHTS[self.behaviours % len(FLIGHTS)]
        self.robot = SimulatedRobot(self.flight, self.direction, ANDROS, seed=self.behaviours)
        self.t0 = t
        self.behaviours += 1
        return self.direction

    def read(self, t: float):
        if self.robot is None:
            self.place(t)
        assert self.robot is not None
        return replace(self.robot.read(t - self.t0), t=t)

    def write(self, command, t: float) -> None:
        if self.robot is not None:
            self.robot.write(command, t - self.t0)

    def close(self) -> None:
        pass


def _datagram(message, ack: int = 0) -> bytes:
    return jc.encode(message, destination=IPD, source=OCU, ack_nak=ack)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--speed", type=float, default=1.0, help="1 = real time (the figure that matters)")
    args = ap.parse_args()

    controller = Controller()
    world = CyclingWorld()
    world.place(0.0)  # the world exists before the service starts, as a real robot does
    loop: TickLoop
    start_ticks_s: list[float] = []
    start_cpu_s: list[float] = []
    step_cpu_s: list[float] = []
    step = controller.step

    def timed_step(t, frame, inbox):
        t0, c0 = time.perf_counter(), time.thread_time()
        result = step(t, frame, inbox)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        step_cpu_s.append(cpu)
        if any(e["event"] == "start" for e in result.record["events"]):
            start_ticks_s.append(wall)
            start_cpu_s.append(cpu)
        return result

    controller.step = timed_step  # type: ignore[method-assign]

    preparer = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="ipd-prepare")
    queue: DatagramQueue
    peer = ("127.0.0.1", 9)
    starts_asked = [0, 0]  # the starts seen when the last Set Behavior was sent, plus one; its tick

    def drain() -> list[Inbound]:
        queue.put(_datagram(jc.QueryComponentStatus()), peer)
        # A Set Behavior sent is held while its flight's model is built: wait for it to start
        # (or 5 s, should it be refused) before sending the next.
        waiting = len(start_ticks_s) == starts_asked[0] - 1 and loop.k - starts_asked[1] < 100
        if controller.lifecycle.idle and loop.k > 2 and not waiting:
            starts_asked[:] = [len(start_ticks_s) + 1, loop.k]
            direction = world.place(loop.t)
            f = world.flight
            queue.put(_datagram(jc.RequestComponentControl(authority_code=6)), peer)
            behaviour = jc.SetBehavior(
                behavior=1 if direction == "ascend" else 2,
                presence_vector=0b10111,
                parameter_1=int(f.rise_in),
                parameter_2=int(f.run_in),
                parameter_3=f.steps,
                parameter_5=0.0,
            )
            queue.put(_datagram(behaviour, ack=1), peer)
        return queue.drain()

    async def run(ticks: int):
        nonlocal queue
        queue = DatagramQueue(
            loop.now,
            screen=controller.screen,
            prepare=controller.preparation,
            defer=off_the_tick(asyncio.get_running_loop(), preparer),
        )
        try:
            return await loop.run(asyncio.Event(), max_ticks=ticks)
        finally:
            preparer.shutdown(wait=False)

    loop = TickLoop(controller, world, tick_s=ANDROS.tick_s, virtual_time=True, speed=args.speed, drain=drain)
    ticks = int(args.minutes * 60 * ANDROS.tick_hz)
    stats = asyncio.run(run(ticks))
    summary = stats.summary()
    completes = controller.counters.get("accepted", 0)
    print(
        json.dumps(
            {
                "benchmark": "runner",
                "minutes": args.minutes,
                "speed": args.speed,
                "period_ms": ANDROS.tick_s * 1000,
                "behaviours_started": len(start_ticks_s),
                "start_tick_ms": {
                    "max": round(max(start_ticks_s, default=0.0) * 1000, 3),
                    "mean": round(sum(start_ticks_s) / max(1, len(start_ticks_s)) * 1000, 3),
                },
                "start_tick_cpu_ms": {
                    "max": round(max(start_cpu_s, default=0.0) * 1000, 3),
                    "mean": round(sum(start_cpu_s) / max(1, len(start_cpu_s)) * 1000, 3),
                },
                "step_cpu_ms": {  # this thread's CPU time in Controller.step: what load does not add
                    "max": round(max(step_cpu_s, default=0.0) * 1000, 3),
                    "p99": round(sorted(step_cpu_s)[int(0.99 * (len(step_cpu_s) - 1))] * 1000, 3),
                },
                "commands_accepted": completes,
                "prepared_off_the_tick": queue.prepared,
                **summary,
                "machine": {
                    "python": sys.version.split()[0],
                    "platform": platform.platform(),
                    "cpus": os.cpu_count(),
                    "load_avg": os.getloadavg(),
                },
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
