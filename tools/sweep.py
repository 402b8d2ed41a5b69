"""Robustness sweep of the stair behaviours (issue 5): ``ipd.service.simulate.run_behavior`` over a grid.

Grid: ascend/descend x steps 2-20 x rise {6, 7, 8.5} x run {9, 10.5, 12} x ``--seeds`` seeds; each
run's start heading is off the stair heading by a seeded draw of up to +-``--heading-off`` deg
(issue 8's range) and its stair heading is drawn too. ``--every K`` keeps every K-th grid point
(a quick look); ``--slips`` adds issue 8's random yaw and back slips (rate 0.25 each).

Success is issue 8's (``ipd.lab.campaign.is_success``): SUCCESS, exact count, no hazard. Prints one JSON
object: runs, success rate, and per failure class the count and up to ``--examples`` reproduce
commands (``ipd sim ... --json``).

    .venv/bin/python tools/sweep.py --jobs 2 [--every 3] [--seeds 2] [--direction descend]
"""

from __future__ import annotations

import argparse
import itertools
import json
import random
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor

from ipd.lab.campaign import Scenario, run_one

RISES = (6.0, 7.0, 8.5)
RUNS = (9.0, 10.5, 12.0)
STEPS = range(2, 21)


def scenarios(args: argparse.Namespace) -> list[Scenario]:
    grid = itertools.product(args.direction, STEPS, RISES, RUNS, range(args.seeds))
    out = []
    for i, (direction, steps, rise, run, s) in enumerate(grid):
        if i % args.every:
            continue
        seed = 1000 * s + i
        rng = random.Random(seed)
        heading = round(rng.uniform(0.0, 360.0), 1)
        off = rng.uniform(-args.heading_off, args.heading_off)
        offset = round(rng.uniform(20.0, 48.0), 1)
        slips: list[str] = []
        if args.slips:
            if rng.random() < 0.25:
                slips.append(f"yaw:{1 + int(rng.random() * steps)}:{round(rng.uniform(3, 15), 1)}")
            if rng.random() < 0.25:
                at = (
                    2 + int(rng.random() * (steps - 1))
                    if direction == "ascend"
                    else 1 + int(rng.random() * (steps - 1))
                )
                room = at - 1 if direction == "ascend" else steps - at
                slips.append(f"back:{at}:{min(1 + int(rng.random() * 2), room)}")
        out.append(
            Scenario(
                i,
                seed,
                direction,
                rise,
                run,
                steps,
                heading,
                offset,
                round((heading + off) % 360, 1),
                tuple(slips),
            )
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--direction", action="append", choices=("ascend", "descend"))
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--heading-off", type=float, default=120.0)
    ap.add_argument("--slips", action="store_true")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--examples", type=int, default=3)
    ap.add_argument("--runs-out", metavar="FILE", help="also write every run record as JSON lines")
    args = ap.parse_args(argv)
    args.direction = args.direction or ["ascend", "descend"]
    todo = scenarios(args)
    t0 = time.monotonic()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            records = list(ex.map(run_one, todo, chunksize=4))
    else:
        records = [run_one(s) for s in todo]
    classes: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        if not r["success"]:
            classes[r["failure_class"] or "?"].append(r)
    if args.runs_out:
        with open(args.runs_out, "w") as f:
            for r in records:
                f.write(json.dumps(r, sort_keys=True) + "\n")
    ok = sum(r["success"] for r in records)
    by_dir = {
        d: round(
            sum(r["success"] for r in records if r["direction"] == d)
            / max(1, sum(r["direction"] == d for r in records)),
            4,
        )
        for d in args.direction
    }
    summary = {
        "runs": len(records),
        "successes": ok,
        "success_rate": round(ok / max(1, len(records)), 4),
        "success_rate_by_direction": by_dir,
        "wall_s": round(time.monotonic() - t0, 1),
        "failure_classes": {
            k: {
                "count": len(v),
                "steps": sorted({r["steps"] for r in v}),
                "reproduce": [r["reproduce"] for r in v[: args.examples]],
            }
            for k, v in sorted(classes.items(), key=lambda kv: -len(kv[1]))
        },
    }
    json.dump(summary, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
