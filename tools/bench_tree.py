"""One tick of the ascend tree (protocol 2, 12 steps), median and 99th percentile microseconds.

The Percepts of a whole simulated climb are recorded first; then only ``BehaviorRunner.tick`` is
timed as they are replayed into a fresh tree (so the tree walks through all its stages).

    .venv/bin/python tools/bench_tree.py [--repeat 3]   # prints one JSON object
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import py_trees

from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.service.simulate import run_behavior
from ipd.trees.builders import ascend_tree
from ipd.trees.runner import BehaviorRunner

PARAMS = StairParams(7.0, 11.0, 12, 0.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    percepts = []
    run_behavior("ascend", PARAMS, seed=0, observer=lambda k: percepts.append(k.percepts))
    samples: list[float] = []
    for r in range(a.repeat):
        py_trees.blackboard.Blackboard.clear()
        runner = BehaviorRunner(ascend_tree(PARAMS, ANDROS), ANDROS, f"bench{r}")
        for p in percepts:
            t0 = time.perf_counter_ns()
            runner.tick(p)
            samples.append((time.perf_counter_ns() - t0) / 1000.0)
    samples.sort()
    out = {
        "ticks": len(samples),
        "median_us": round(statistics.median(samples), 1),
        "p99_us": round(samples[int(0.99 * (len(samples) - 1))], 1),
        "max_us": round(samples[-1], 1),
        "budget_us": 1e6 / ANDROS.tick_hz,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
