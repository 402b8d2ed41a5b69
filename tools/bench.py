"""All the benchmarks of issue 8 as one JSON object, with the machine and the package versions.

* ``tick_compute``: ``Controller.step`` (decode, lifecycle, perception, tree) alone, in the simulated
  world in virtual time, climbs up and down back to back: median, p99, max microseconds;
* ``realtime`` and ``realtime_flooded``: the service's loop (``TickLoop.run`` at speed 1, the asyncio
  UDP side on 127.0.0.1, trace and JSON log written to a temporary directory) for ``--minutes``:
  lateness of each tick against its deadline, compute per tick, overruns; the second run while
  ``tools/flood.py`` (another process) sends 5,000 datagrams a second, valid, malformed and
  unauthorized mixed;
* ``replay`` and ``sim``: speed as multiples of real time (``tools/bench_replay.py``, ``tools/bench_sim.py``);
* ``codec``: encodes and decodes per second (``tools/bench_codec.py``); ``tree``: one tree tick
  (``tools/bench_tree.py``).

The existing tools are imported and run, not copied. Figures and limits: docs/PERFORMANCE.md.

    .venv/bin/python tools/bench.py                 # 2 x 5 minutes of real-time loop, ~12 min in all
    .venv/bin/python tools/bench.py --minutes 0.5   # a quick look
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import json
import math
import os
import platform
import socket
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path
from typing import Any

TOOLS = Path(__file__).resolve().parent
sys.path.insert(0, str(TOOLS))

import bench_codec  # noqa: E402
import bench_replay  # noqa: E402
import bench_runner  # noqa: E402
import bench_sim  # noqa: E402
import bench_tree  # noqa: E402

import jaus_codec as jc  # noqa: E402
from ipd.core.profile import ANDROS  # noqa: E402
from ipd.service.controller import Controller, Inbound  # noqa: E402
from ipd.service.tickloop import TickLoop  # noqa: E402

PACKAGES = ("ipd", "py_trees", "transitions", "numpy", "structlog", "pyserial", "aiohttp", "hypothesis")


def machine() -> dict[str, Any]:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "load_avg_at_start": [round(x, 2) for x in os.getloadavg()],
        "packages": versions,
    }


class Workload:
    """What keeps the controller busy, as in ``tools/bench_runner.py``: a Query Component Status
    every tick, and whenever the IPD is idle a fresh world and the next Set Behavior (12 steps,
    ascend and descend alternating)."""

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.world = bench_runner.CyclingWorld()
        self.started = 0

    def inbox(self, k: int, t: float) -> list[Inbound]:
        out = [bench_runner._datagram(jc.QueryComponentStatus(), t)]
        if self.controller.lifecycle.idle and k > 2:
            behaviour = 1 if self.world.place(t) == "ascend" else 2
            self.started += 1
            out.append(bench_runner._datagram(jc.RequestComponentControl(authority_code=6), t))
            s = bench_runner.STAIRS
            message = jc.SetBehavior(
                behavior=behaviour,
                presence_vector=0b10111,
                parameter_1=int(s.rise_in),
                parameter_2=int(s.run_in),
                parameter_3=s.steps,
                parameter_5=s.heading_deg,
            )
            out.append(bench_runner._datagram(message, t, ack=1))
        return out


def _percentiles_us(samples: list[float]) -> dict[str, float]:
    data = sorted(samples)
    if not data:
        return {"median": math.nan, "p99": math.nan, "max": math.nan}
    rank = max(0, math.ceil(0.99 * len(data)) - 1)
    return {
        "median": round(data[len(data) // 2] * 1e6, 1),
        "p99": round(data[rank] * 1e6, 1),
        "max": round(data[-1] * 1e6, 1),
    }


def tick_compute(ticks: int) -> dict[str, Any]:
    """``Controller.step`` alone, timed per tick, over ``ticks`` virtual ticks of back-to-back climbs."""
    controller = Controller()
    work = Workload(controller)
    samples = []
    for k in range(ticks):
        t = k * ANDROS.tick_s
        inbox = work.inbox(k, t)
        frame = work.world.read(t)
        t0 = time.perf_counter()
        result = controller.step(t, frame, inbox)
        samples.append(time.perf_counter() - t0)
        work.world.write(result.command, t)
    return {
        "ticks": ticks,
        "behaviours_started": work.started,
        "tick_us": _percentiles_us(samples),
        "budget_us": ANDROS.tick_s * 1e6,
    }


async def _realtime(minutes: float, flood_rate: float, tmp: Path) -> dict[str, Any]:
    from ipd.service.server import DatagramQueue, JausProtocol, configure_logging, log_event
    from ipd.service.trace import TraceWriter

    controller = Controller()
    work = Workload(controller)
    trace = TraceWriter(tmp / f"trace-{flood_rate:g}.jsonl", header={"bench": "realtime"})
    log_file = open(tmp / f"log-{flood_rate:g}.jsonl", "w", encoding="utf-8")  # noqa: SIM115
    writer = configure_logging(log_file)
    loop = TickLoop(
        controller,
        work.world,
        tick_s=ANDROS.tick_s,
        virtual_time=True,
        speed=1.0,
        record=trace.write,
        log=log_event,
    )
    queue = DatagramQueue(loop.now)
    loop.drain = lambda: queue.drain() + work.inbox(loop.k, loop.t)
    transport, protocol = await asyncio.get_running_loop().create_datagram_endpoint(
        lambda: JausProtocol(queue), local_addr=("127.0.0.1", 0)
    )
    with contextlib.suppress(OSError):
        transport.get_extra_info("socket").setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
    loop.send = protocol.send
    host, port = transport.get_extra_info("sockname")[:2]
    flooder = None
    if flood_rate:
        flooder = subprocess.Popen(
            [
                sys.executable,
                str(TOOLS / "flood.py"),
                "--to",
                f"{host}:{port}",
                "--rate",
                str(flood_rate),
                "--seconds",
                str(minutes * 60),
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
    try:
        stats = await loop.run(asyncio.Event(), max_ticks=int(minutes * 60 * ANDROS.tick_hz))
    finally:
        transport.close()
        trace.close()
        writer.close()
        log_file.close()
    summary = stats.summary()
    summary.pop("histogram")
    out: dict[str, Any] = {
        "minutes": minutes,
        "ticks": summary["ticks"],
        "overruns": summary["overruns"],
        "late_ticks": summary["late_ticks"],
        "skipped_deadlines": summary["skipped_deadlines"],
        "lateness_us": {k: round(v, 1) for k, v in summary["lateness_us"].items()},
        "tick_us": {k: round(v, 1) for k, v in summary["tick_us"].items()},
        "behaviours_started": work.started,
        "datagrams_received": queue.received,
        "queue_overflow": queue.overflow,
        "log_lines_dropped": writer.dropped,
        "counters": {k: controller.counters[k] for k in ("malformed", "refused", "queries", "accepted")},
    }
    if flooder is not None:
        flood_out, _ = flooder.communicate(timeout=60)
        out["flood"] = json.loads(flood_out.strip().splitlines()[-1])
    return out


def realtime(minutes: float, flood_rate: float) -> dict[str, Any]:
    import structlog

    with tempfile.TemporaryDirectory(prefix="ipd-bench-") as tmp:
        try:
            return asyncio.run(_realtime(minutes, flood_rate, Path(tmp)))
        finally:
            structlog.reset_defaults()


def _json_of(main: Any, argv: list[str] | None = None) -> dict[str, Any]:
    """Run a tool's ``main`` and parse the JSON object it prints (tools that read ``sys.argv``
    get ``argv`` there)."""
    buf = io.StringIO()
    saved = sys.argv
    sys.argv = [main.__module__, *(argv or [])]
    try:
        with contextlib.redirect_stdout(buf):
            main(argv) if _takes_argv(main) else main()
    finally:
        sys.argv = saved
    return json.loads(buf.getvalue())


def _takes_argv(fn: Any) -> bool:
    import inspect

    return bool(inspect.signature(fn).parameters)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=5.0, help="length of each real-time loop run")
    ap.add_argument("--flood-rate", type=float, default=5000.0, help="datagrams a second in the flooded run")
    ap.add_argument("--compute-ticks", type=int, default=6000, help="virtual ticks for tick_compute")
    ap.add_argument("--codec-seconds", type=float, default=2.0)
    ap.add_argument("--skip-realtime", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    out: dict[str, Any] = {"benchmark": "ipd", "machine": machine()}
    out["tick_compute"] = tick_compute(args.compute_ticks)
    out["tree"] = _json_of(bench_tree.main, [])
    out["codec"] = _json_of(bench_codec.main, ["--seconds", str(args.codec_seconds)])
    out["sim"] = _json_of(bench_sim.main, [])
    out["replay"] = _json_of(bench_replay.main, [])
    if not args.skip_realtime:
        out["realtime"] = realtime(args.minutes, 0.0)
        out["realtime_flooded"] = realtime(args.minutes, args.flood_rate)
    out["limits"] = {
        "tick_period_us": ANDROS.tick_s * 1e6,
        "andros_link_hz": ANDROS.link_rate_hz,
        "wifi_80211b_messages_per_s": "about 1,000-2,000 small UDP datagrams/s (see docs/PERFORMANCE.md)",
    }
    out["wall_s"] = round(time.monotonic() - t0, 1)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
