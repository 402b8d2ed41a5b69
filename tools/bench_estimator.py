"""Cost of the stair-position estimator's tick (``StairEstimator.update``) in the closed loop.

One closed-loop ascent and one descent of a ``--steps`` flight (7 in rise, 11 in run, seed 3, the
estimator counter) are run once while every ``reset``/``update`` call of the estimator is recorded;
the calls are then replayed ``--repeat`` times on a fresh estimator, timed by CPU. The replay checks
it reproduced the recorded estimates. Printed as one JSON object: updates, CPU microseconds an
update (best of the repeats, and the median), the belief's support in cells (median, p95) and the
load average. Compare two versions of the code by running this on each, one after the other.

    .venv/bin/python tools/bench_estimator.py [--repeat 3] [--steps 12]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import numpy as np

from ipd.core import stair_estimator as se
from ipd.core.stair_geometry import StairParams
from ipd.service.simulate import run_behavior


def record(steps: int) -> tuple[list[tuple[str, tuple, dict]], list[Any], list[int]]:
    """The estimator's calls over one ascent and one descent, their estimates, the support sizes."""
    calls: list[tuple[str, tuple, dict]] = []
    estimates: list[Any] = []
    support: list[int] = []
    reset, update = se.StairEstimator.reset, se.StairEstimator.update

    def recording_reset(self: se.StairEstimator, *a: Any, **k: Any) -> None:
        calls.append(("reset", a, k))
        reset(self, *a, **k)

    def recording_update(self: se.StairEstimator, *a: Any, **k: Any) -> se.StairEstimate:
        calls.append(("update", a, k))
        support.append(self.hi - self.lo)
        estimates.append(out := update(self, *a, **k))
        return out

    se.StairEstimator.reset, se.StairEstimator.update = recording_reset, recording_update  # type: ignore[method-assign]
    try:
        for direction in ("ascend", "descend"):
            run_behavior(direction, StairParams(7, 11, steps, 0), seed=3)
    finally:
        se.StairEstimator.reset, se.StairEstimator.update = reset, update  # type: ignore[method-assign]
    return calls, estimates, support


def replay(calls: list[tuple[str, tuple, dict]]) -> tuple[float, list[se.StairEstimate]]:
    """CPU seconds to replay ``calls`` on a fresh estimator, and its estimates."""
    est = se.StairEstimator()
    out = []
    t0 = time.process_time()
    for kind, a, k in calls:
        if kind == "reset":
            est.reset(*a, **k)
        else:
            out.append(est.update(*a, **k))
    return time.process_time() - t0, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="replays; the best is reported (default 3)")
    ap.add_argument("--steps", type=int, default=12, help="steps of the flight (default 12)")
    args = ap.parse_args()
    if args.repeat < 1 or not 2 <= args.steps <= 200:
        ap.error("--repeat must be >= 1 and --steps 2..200")
    calls, recorded, support = record(args.steps)
    n = len(recorded)
    times = []
    for _ in range(args.repeat):
        cpu, estimates = replay(calls)
        if estimates != recorded:
            print(json.dumps({"error": "the replay did not reproduce the recorded estimates"}))
            return 1
        times.append(cpu / n * 1e6)
    print(
        json.dumps(
            {
                "steps": args.steps,
                "updates": n,
                "us_per_update_best": round(min(times), 1),
                "us_per_update_median": round(statistics.median(times), 1),
                "support_cells_p50": float(np.percentile(support, 50)),
                "support_cells_p95": float(np.percentile(support, 95)),
                "load_average_1min": round(os.getloadavg()[0], 2),
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
