"""MCAP export and the live Foxglove server: file size per minute of climb, export speed, cost per tick.

Records a simulated ascent through the Controller (``ipd sim ascend --rise 7 --run 11 --steps N
--heading 90 --seed 3 --record``, as docs/trace_format.md measures), then, best of ``--repeat``:

* ``ipd export``: the MCAP file's bytes (and bytes per minute of climb), the export's wall and CPU
  time, in ticks a second and as a multiple of real time;
* the live server's cost per tick, in CPU time, split where the work happens: ``offer`` (what the
  20 Hz tick itself pays: a reference into a bounded queue, and the simulated world's truth), and the
  pump between ticks (folding the tree always; building, JSON-encoding and queueing the frames of
  every channel for one client subscribed to everything), both fed the trace's records in order;
* end to end over a real socket: the live climb (``ipd.observe.foxglove_live.run_live_sim``) at
  ``--speed`` times real time with one real WebSocket client reading every channel, the tick loop's
  own figures (per-tick compute, overruns) and the pump's time per tick.

Usage: ``python tools/bench_foxglove.py [--steps 12] [--repeat 5] [--speed 10]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

from ipd.core.stair_geometry import StairParams
from ipd.observe.export import TruthReplay, export_mcap
from ipd.observe.foxglove_live import FoxgloveServer, _Client
from ipd.observe.replay import load_trace, profile_of
from ipd.service.recording import run_recorded
from ipd.service.trace import command_from_json


def _records(trace_path: Path) -> tuple[dict, list[tuple[dict, object]], float]:
    """The live records (tick lines with ``tree_nodes`` on the tick a tree started), each with its
    world's truth, and the CPU s per tick of reading that truth (``SimulatedRobot.truth``, built
    once per tick after the write, as the tick's ``offer`` reads it)."""
    trace = load_trace(trace_path)
    world = TruthReplay.from_header(trace.header, profile_of(trace.header))
    assert world is not None
    out, truth_cpu = [], 0.0
    for item in trace.ticks:
        robot = world.robot
        robot.read(item.t)
        robot.write(command_from_json(item.line["command"]), item.t)
        cpu = time.process_time()
        truth = robot.truth
        truth_cpu += time.process_time() - cpu
        out.append((item.line, truth))
    return trace.header, out, truth_cpu / len(out)


def _offer_cost(header: dict, records: list[tuple[dict, object]]) -> float:
    """CPU s per tick of ``FoxgloveServer.offer`` (the truth handed over as a reference)."""
    server = FoxgloveServer("127.0.0.1", 0, header, profile=profile_of(header))
    truths = iter([t for _, t in records])
    server.truth = lambda: next(truths)
    cpu = time.process_time()
    for line, _ in records:
        server.offer(line)
    return (time.process_time() - cpu) / len(records)


def _pump_cost(header: dict, records: list[tuple[dict, object]], subscribed: bool) -> float:
    """CPU s per tick of the pump (no socket): the tree folded, and with ``subscribed`` every
    channel built, encoded and framed for one client."""
    server = FoxgloveServer("127.0.0.1", 0, header, profile=profile_of(header))
    if subscribed:
        client = _Client(ws=None)
        client.queue = deque()  # unbounded here: measure the building, not the dropping
        client.by_channel = {cid: 1000 + cid for cid in server.channels}
        server.clients.append(client)
    cpu = time.process_time()
    for line, truth in records:
        server._publish(line, truth)
    return (time.process_time() - cpu) / len(records)


_CLIENT = """
import asyncio, json, struct, sys
from websockets.asyncio.client import connect
async def main(url):
    async with connect(url, subprotocols=["foxglove.websocket.v1"], max_size=None) as ws:
        await ws.recv(); adv = json.loads(await ws.recv())
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": c["id"], "channelId": c["id"]} for c in adv["channels"]]}))
        n = size = 0
        try:
            async for frame in ws:
                n += 1; size += len(frame)
        except Exception:
            pass
        print(json.dumps({"frames": n, "bytes": size}))
asyncio.run(main(sys.argv[1]))
"""


def _end_to_end(steps: int, speed: float) -> dict:
    from ipd.observe.foxglove_live import run_live_sim

    client: list[subprocess.Popen[str]] = []

    def bound(address: str) -> None:
        client.append(
            subprocess.Popen(
                [sys.executable, "-c", _CLIENT, f"ws://{address}"], stdout=subprocess.PIPE, text=True
            )
        )
        time.sleep(1.0)  # the client connects and subscribes while the first second of the climb runs

    summary = run_live_sim(
        "ascend", StairParams(7, 11, steps, 90.0), "127.0.0.1", 0, seed=3, speed=speed, on_bound=bound
    )
    out, _ = client[0].communicate(timeout=60)
    live = summary["foxglove"]
    got = json.loads(out)
    return {
        "ticks": summary["ticks"],
        "speed": speed,
        "tick_us": {k: round(v, 1) for k, v in live["runner"].items()},
        "overruns": live["overruns"],
        "late_ticks": live["late_ticks"],
        "pump_us_per_tick": round(live["pump_s"] / live["records"] * 1e6, 1),
        "client_frames": got["frames"],
        "client_bytes_per_s_of_climb": round(got["bytes"] / (summary["ticks"] * 0.05)),
        "client_dropped": live["client_dropped"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--speed", type=float, default=10.0, help="end to end: times real time")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        trace = Path(tmp) / "ascent.jsonl"
        run_recorded("ascend", StairParams(7, 11, args.steps, 90.0), trace, seed=3)
        out = Path(tmp) / "ascent.mcap"
        best = None
        for _ in range(args.repeat):
            cpu = time.process_time()
            report = export_mcap(trace, out)
            cpu = time.process_time() - cpu
            if best is None or report.wall_s < best[0].wall_s:
                best = (report, cpu)
        assert best is not None
        report, cpu = best
        header, records, truth_s = _records(trace)
        offer = min(_offer_cost(header, records) for _ in range(args.repeat))
        fold = min(_pump_cost(header, records, False) for _ in range(args.repeat))
        full = min(_pump_cost(header, records, True) for _ in range(args.repeat))
        result = {
            "climb": f"ascend, {args.steps} steps of 7 x 11 in, seed 3",
            "ticks": report.ticks,
            "climb_s": round(report.duration_s, 2),
            "trace_bytes": trace.stat().st_size,
            "mcap_bytes": report.bytes,
            "mcap_bytes_per_minute": round(report.bytes / report.duration_s * 60),
            "mcap_messages": report.messages,
            "export_wall_s": round(report.wall_s, 3),
            "export_cpu_s": round(cpu, 3),
            "export_ticks_per_s": round(report.ticks / report.wall_s),
            "export_x_real_time": round(report.duration_s / report.wall_s, 1),
            "live_tick_truth_us": round(truth_s * 1e6, 2),
            "live_tick_offer_us": round(offer * 1e6, 2),
            "live_pump_us_per_tick_no_subscriber": round(fold * 1e6, 1),
            "live_pump_us_per_tick_one_client_all_channels": round(full * 1e6, 1),
            "end_to_end": _end_to_end(args.steps, args.speed),
        }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
