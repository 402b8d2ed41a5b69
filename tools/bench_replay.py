"""Replay speed as a multiple of real time (issue 7 aims for >= 500x).

Records a simulated ascent through the Controller (``ipd.recording``), then replays it with and
without comparison, best of ``--repeat`` runs. Usage: ``python tools/bench_replay.py [--steps 12]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from ipd.recording import run_recorded
from ipd.replay import load_trace, replay_trace
from ipd.stair_geometry import StairParams


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--trace", help="an existing trace to replay instead of recording one")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.trace) if args.trace else Path(tmp) / "ascent.jsonl"
        if not args.trace:
            run_recorded("ascend", StairParams(7, 11, args.steps, 0.0), path, seed=1)
        t0 = time.perf_counter()
        trace = load_trace(path)
        load_s = time.perf_counter() - t0
        out = {"ticks": len(trace.ticks), "sim_s": round(trace.duration_s, 2), "load_s": round(load_s, 3)}
        for compare in (True, False):
            best = min(
                (replay_trace(trace, compare=compare) for _ in range(args.repeat)), key=lambda r: r.wall_s
            )
            assert best.identical
            key = "compare" if compare else "no_compare"
            out[f"{key}_wall_s"] = round(best.wall_s, 3)
            out[f"{key}_x_real_time"] = round(best.speed_x, 1)
            out[f"{key}_us_per_tick"] = round(best.wall_s / best.ticks * 1e6, 1)
        out["with_load_x_real_time"] = round(trace.duration_s / (load_s + out["compare_wall_s"]), 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
