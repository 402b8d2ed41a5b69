"""Halt error of the thesis controller vs the predictive halt, in the simulator (SPEC.md section 6).

For each controller: N commanded flipper angles (front track, Set Auxiliary Actuators tree) and N
commanded headings (align platform), each from where the last one ended, seeded. The error is the
*actual* one, ground truth after the motion has stopped (the thesis's plumb compass / final heading),
beside the error the controller saw when it finished. Oscillation = direction reversals.

    .venv/bin/python tools/halt_error.py [--n 50] [--seed 0]   # prints one JSON object
"""

from __future__ import annotations

import argparse
import json
import random
import statistics

import py_trees

from ipd.core.fuzzy import heading_error_deg
from ipd.core.perception import Perception
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.trees.actions import AlignPlatform, ComputeStairGeometry
from ipd.trees.builders import aux_actuator_tree
from ipd.trees.runner import BehaviorRunner

FLAT = StairParams(7.0, 11.0, 3, 0.0)  # the robot stays far back on the floor


def _drive(robot, perception, runner, k, max_ticks=2000):
    """Tick until the tree finishes, then 1 s of STOP; returns (k, reversals, percepts at the end)."""
    p, last_sign, reversals, start = None, 0.0, 0, k
    while not runner.finished and k - start < max_ticks:
        t = k / ANDROS.tick_hz
        p = perception.update(robot.read(t))
        cmd = runner.tick(p)
        robot.write(cmd, t)
        v = cmd.front_track_pct or cmd.rotational_z_pct
        if v:
            s = 1.0 if v > 0 else -1.0
            reversals += last_sign != 0.0 and s != last_sign
            last_sign = s
        k += 1
    seen = p
    for _ in range(20):
        t = k / ANDROS.tick_hz
        perception.update(robot.read(t))
        robot.write(runner.tick(seen) if not runner.finished else runner.halt(), t)
        k += 1
    return k, reversals, seen


def tracks(controller: str, n: int, seed: int) -> dict:
    rng = random.Random(seed)
    robot = SimulatedRobot(FLAT, "ascend", seed=seed, start_offset_in=200.0)
    perception = Perception(ANDROS)
    perception.reset("ascend")
    k, seen_err, errs, osc = 0, [], [], 0
    for i in range(n):
        target = rng.uniform(-60.0, 80.0)
        runner = BehaviorRunner(aux_actuator_tree(target, None, ANDROS, controller), ANDROS, f"halt{i}")
        k, rev, p = _drive(robot, perception, runner, k)
        osc += rev
        seen_err.append(abs(p.track_front_deg - target))
        errs.append(abs(robot.truth.front_flipper_deg - target))
        py_trees.blackboard.Blackboard.clear()
    return _stats(errs, seen_err, osc)


def headings(controller: str, n: int, seed: int) -> dict:
    rng = random.Random(seed + 1000)
    robot = SimulatedRobot(FLAT, "ascend", seed=seed, start_offset_in=200.0)
    perception = Perception(ANDROS)
    perception.reset("ascend")
    k, seen_err, errs, osc = 0, [], [], 0
    heading = 0.0
    for i in range(n):
        target = (heading + rng.choice((-1, 1)) * rng.uniform(10.0, 170.0)) % 360.0
        root = py_trees.composites.Sequence(
            "Align test",
            memory=True,
            children=[
                ComputeStairGeometry("Geometry", StairParams(7.0, 11.0, 3, target), ANDROS),
                AlignPlatform("Align platform", ANDROS, controller),
            ],
        )
        runner = BehaviorRunner(root, ANDROS, f"head{i}")
        k, rev, p = _drive(robot, perception, runner, k)
        osc += rev
        seen_err.append(abs(heading_error_deg(target, p.heading_deg)))
        heading = robot.truth.heading_deg
        errs.append(abs(heading_error_deg(target, heading)))
        py_trees.blackboard.Blackboard.clear()
    return _stats(errs, seen_err, osc)


def _stats(errs: list[float], seen: list[float], osc: int) -> dict:
    return {
        "n": len(errs),
        "mean_error_deg": round(statistics.fmean(errs), 3),
        "sd_error_deg": round(statistics.pstdev(errs), 3),
        "max_error_deg": round(max(errs), 3),
        "mean_error_seen_by_controller_deg": round(statistics.fmean(seen), 3),
        "reversals": osc,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    out = {
        c: {"tracks": tracks(c, a.n, a.seed), "heading": headings(c, a.n, a.seed)}
        for c in ("thesis", "predictive")
    }
    out["thesis_measured"] = {"tracks_mean_deg": 3.4, "heading_mean_deg": 5.9}  # SPEC.md section 6
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
