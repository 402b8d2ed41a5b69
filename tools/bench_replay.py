"""Replay speed as a multiple of real time (issue 7 aims for >= 500x), and the trace's cost.

Records a simulated ascent through the Controller (the closed loop, ``ipd.service.closed_loop``),
then, best of ``--repeat`` runs: the Controller's own step alone (ticks/s), and replay with and
without comparison. Each is timed on the wall clock and on this process's CPU time (``cpu``): the
machine is shared, and the CPU figure is the one other engineers' jobs do not move. Also the
trace's bytes a tick. Usage:
``python tools/bench_replay.py [--steps 12] [--repeat 5] [--trace FILE]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from ipd.core.stair_geometry import StairParams
from ipd.observe.replay import Trace, controller_for, load_trace, replay_trace
from ipd.service.recording import run_recorded


def _steps_only(trace: Trace) -> tuple[float, float]:
    """(wall s, cpu s) of ``Controller.step`` over every tick, nothing else."""
    controller = controller_for(trace.header)
    wall, cpu = time.perf_counter(), time.process_time()
    for item in trace.ticks:
        controller.step(item.t, item.frame, item.inbox)
    return time.perf_counter() - wall, time.process_time() - cpu


def _replay(trace: Trace, compare: bool) -> tuple[float, float]:
    cpu = time.process_time()
    report = replay_trace(trace, compare=compare)
    cpu = time.process_time() - cpu
    assert report.identical, report.first_difference
    return report.wall_s, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--trace", help="an existing trace to replay instead of recording one")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.trace) if args.trace else Path(tmp) / "ascent.jsonl"
        if not args.trace:
            run_recorded("ascend", StairParams(7, 11, args.steps, 0.0), path, seed=1)
        t0 = time.perf_counter()
        trace = load_trace(path)
        load_s = time.perf_counter() - t0
        n, span = len(trace.ticks), trace.duration_s + 0.05
        size = sum(p.stat().st_size for p in [path])
        out = {
            "ticks": n,
            "sim_s": round(trace.duration_s, 2),
            "trace_bytes": size,
            "bytes_per_tick": round(size / n),
            "load_s": round(load_s, 3),
        }
        replay_trace(trace, compare=False)  # warm up: first-call costs (caches, allocator) happen once
        runs = [_steps_only(trace) for _ in range(args.repeat)]
        wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
        out["step_us_per_tick"] = round(wall / n * 1e6, 1)
        out["step_ticks_per_s"] = round(n / wall)
        out["step_ticks_per_s_cpu"] = round(n / cpu)
        for compare in (True, False):
            key = "compare" if compare else "no_compare"
            runs = [_replay(trace, compare) for _ in range(args.repeat)]
            wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
            out[f"{key}_wall_s"] = round(wall, 3)
            out[f"{key}_us_per_tick"] = round(wall / n * 1e6, 1)
            out[f"{key}_x_real_time"] = round(span / wall, 1)
            out[f"{key}_x_real_time_cpu"] = round(span / cpu, 1)
        out["with_load_x_real_time"] = round(trace.duration_s / (load_s + out["compare_wall_s"]), 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
