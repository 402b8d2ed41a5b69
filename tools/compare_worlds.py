"""The same campaign scenarios in both worlds (issue 13: "one comparison of the same 50 scenarios").

    .venv/bin/python tools/compare_worlds.py --runs 50 --seed S [--workers 1] [--out FILE.json]
        [--counter estimator|rules] [--steps LO-HI] [--slip-rate P]

Run ``i`` is ``ipd.lab.campaign.draw_scenario(S, i, ...)`` in each world, run by the campaign's own
runner (``run_one`` through ``run_campaign`` on a ``LocalPool``): the same run seed, so the same
base scenario (direction, rise, run, steps, headings, start offset, slips, overhang and nosing
rounding); each world then keeps its own surface draws (the kinematic world's texture, the physics
world's tread friction, docs/CAMPAIGN.md "What a run draws"). Each run's success is the campaign's
(``is_success``). Writes one JSON object to ``--out`` (each world's campaign summary, the agreement
counts overall and per protocol, every run's pair of outcomes with both reproduce lines) and prints
the comparison as markdown tables. Exit 0 when it ran (whatever the runs gave), 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import time
from typing import Any

from ipd.cli.campaign import steps_range
from ipd.core.profile import ANDROS
from ipd.lab import campaign

WORLDS = ("kinematic", "physics")
_PAIR_KEYS = ("success", "failure_class", "reproduce")
OUTCOMES = ("both", "only_kinematic", "only_physics", "neither")


def outcome(kinematic_ok: bool, physics_ok: bool) -> str:
    """Which worlds a scenario succeeded in: one of :data:`OUTCOMES`."""
    if kinematic_ok and physics_ok:
        return "both"
    if kinematic_ok:
        return "only_kinematic"
    return "only_physics" if physics_ok else "neither"


def run_world(args: argparse.Namespace, world: str) -> list[dict[str, Any]]:
    """The campaign's runs 0..runs-1 in ``world``, sorted by run index."""
    scenarios = [
        campaign.draw_scenario(
            args.seed, i, args.slip_rate, "predictive", args.counter, world, True, args.steps
        )
        for i in range(args.runs)
    ]
    pool = campaign.LocalPool(args.workers)
    try:
        return campaign.run_campaign(scenarios, pool, io.StringIO())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _counts(pairs: list[dict[str, Any]]) -> dict[str, int]:
    got = dict.fromkeys(OUTCOMES, 0)
    for p in pairs:
        got[p["outcome"]] += 1
    return got


def compare(records: dict[str, list[dict[str, Any]]], config: dict[str, Any]) -> dict[str, Any]:
    """The comparison of the same runs' ``records`` per world (each sorted by run index)."""
    kin, phy = records["kinematic"], records["physics"]
    assert [r["run"] for r in kin] == [r["run"] for r in phy]
    pairs = []
    for k, p in zip(kin, phy, strict=True):
        sk = k["scenario"]
        pairs.append(
            {
                "run": k["run"],
                "seed": k["seed"],
                "direction": sk["direction"],
                "steps": sk["steps"],
                "protocol": k.get("protocol", p.get("protocol")),
                "outcome": outcome(k["success"], p["success"]),
                **{
                    w: {
                        "success": r["success"],
                        "failure_class": r["failure_class"],
                        "reproduce": r["reproduce"],
                    }
                    for w, r in (("kinematic", k), ("physics", p))
                },
            }
        )
    protocols = sorted({str(p["protocol"]) for p in pairs})
    by_protocol = {}
    for proto in protocols:
        group = [p for p in pairs if str(p["protocol"]) == proto]
        by_protocol[proto] = {
            "runs": len(group),
            **{f"{w}_successes": sum(p[w]["success"] for p in group) for w in WORLDS},
            **_counts(group),
        }
    classes = sorted({c for recs in records.values() for r in recs if (c := r["failure_class"])})
    return {
        "config": config,
        "runs": len(pairs),
        "successes": {w: sum(r["success"] for r in records[w]) for w in WORLDS},
        "agreement": _counts(pairs),
        "by_protocol": by_protocol,
        "failure_classes": {
            c: {w: sum(r["failure_class"] == c for r in records[w]) for w in WORLDS} for c in classes
        },
        "summaries": {w: campaign.summarize(records[w], {**config, "world": w}) for w in WORLDS},
        "pairs": pairs,
    }


def _pct(k: int, n: int) -> str:
    return f"{k}/{n} ({100 * k / n:.1f} %)" if n else "-"


def markdown(result: dict[str, Any]) -> str:
    """The comparison as markdown tables."""
    n = result["runs"]
    ok = result["successes"]
    a = result["agreement"]
    cfg = result["config"]
    lines = [
        f"Same {n} scenarios (campaign seed {cfg['seed']}, counter {cfg['counter']}, "
        f"steps {cfg['steps'][0]}-{cfg['steps'][1]}).",
        "",
        "| | kinematic | physics |",
        "|---|---|---|",
        f"| success | {_pct(ok['kinematic'], n)} | {_pct(ok['physics'], n)} |",
        "",
        "| both | only kinematic | only physics | neither |",
        "|---|---|---|---|",
        f"| {a['both']} | {a['only_kinematic']} | {a['only_physics']} | {a['neither']} |",
        "",
        "| protocol | runs | kinematic | physics | both | only kinematic | only physics | neither |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for proto, g in result["by_protocol"].items():
        lines.append(
            f"| {proto} | {g['runs']} | {_pct(g['kinematic_successes'], g['runs'])} | "
            f"{_pct(g['physics_successes'], g['runs'])} | {g['both']} | {g['only_kinematic']} | "
            f"{g['only_physics']} | {g['neither']} |"
        )
    lines += ["", "| failure class | kinematic | physics |", "|---|---|---|"]
    for c, by_world in result["failure_classes"].items():
        lines.append(f"| {c.replace('|', '/')} | {by_world['kinematic']} | {by_world['physics']} |")
    if not result["failure_classes"]:
        lines.append("| (none) | 0 | 0 |")
    return "\n".join(lines)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="compare_worlds.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 2)[2],
    )  # fmt: skip
    p.add_argument("--runs", type=int, default=50, help="scenarios (default 50, issue 13)")
    p.add_argument("--seed", type=int, required=True, help="campaign seed (>= 0)")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--out", default="out/compare_worlds.json", metavar="FILE", help="the JSON written")
    p.add_argument("--counter", choices=("estimator", "rules"), default=ANDROS.counter, help="stair counter")
    p.add_argument(
        "--steps", type=steps_range, default=campaign.STEPS, metavar="LO-HI",
        help=f"steps drawn, inclusive (default {campaign.STEPS[0]}-{campaign.STEPS[1]}, as ipd campaign)",
    )  # fmt: skip
    p.add_argument("--slip-rate", type=float, default=campaign.DEFAULT_SLIP_RATE, metavar="P")
    args = p.parse_args(argv)
    if args.runs < 1 or args.seed < 0 or args.workers < 1 or not 0.0 <= args.slip_rate <= 1.0:
        p.error("want --runs >= 1, --seed >= 0, --workers >= 1 and --slip-rate in [0, 1]")
    parent = os.path.dirname(args.out)
    if parent and not os.path.isdir(parent):
        if parent != "out":
            p.error(f"--out {args.out}: folder {parent} does not exist")
        os.makedirs(parent, exist_ok=True)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    args.steps = tuple(args.steps)
    config = {
        "seed": args.seed,
        "runs": args.runs,
        "counter": args.counter,
        "controller": "predictive",
        "steps": args.steps,
        "slip_rate": args.slip_rate,
        "workers": args.workers,
    }
    records, wall = {}, {}
    for world in WORLDS:
        t0 = time.monotonic()
        records[world] = run_world(args, world)
        wall[world] = round(time.monotonic() - t0, 2)
    result = compare(records, config)
    result["wall_time_s"] = wall
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    print(markdown(result))
    print(f"\n{args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
