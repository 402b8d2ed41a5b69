"""Simulated ticks per second of the stair world (issue 4 aims for >= 20,000 on one core).

Two figures, printed as one JSON object:
* ``ticks_per_s``: the world alone, ``read(t)`` + ``write(cmd, t)`` per tick, over a whole 12-step
  ascent driven by a pre-recorded command list (what a campaign pays on top of its controller);
* ``harness_ticks_per_s``: the same climb with the scripted climber and a ground-truth read a tick.

    .venv/bin/python tools/bench_sim.py [--repeat 3] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import time

from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.hardware.sim.scripted import ScriptedClimber, run


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    params = StairParams(7.0, 11.0, 12, heading_deg=90.0)
    best_world = best_harness = 0.0
    n_ticks = 0
    for _ in range(args.repeat):
        robot = SimulatedRobot(params, "ascend", seed=args.seed)
        climber = ScriptedClimber(robot, catch_at=params.steps)
        t0 = time.perf_counter()
        ticks = run(robot, climber, 200.0, until=lambda tr, c=climber: c.phase == "done")
        best_harness = max(best_harness, len(ticks) / (time.perf_counter() - t0))
        commands = [tk.command for tk in ticks]
        n_ticks = len(commands)
        robot = SimulatedRobot(params, "ascend", seed=args.seed)
        hz = robot.profile.tick_hz
        read, write = robot.read, robot.write
        t0 = time.perf_counter()
        for i, cmd in enumerate(commands):
            t = i / hz
            read(t)
            write(cmd, t)
        best_world = max(best_world, n_ticks / (time.perf_counter() - t0))
        assert robot.truth.left_stairs
    print(
        json.dumps(
            {
                "ticks": n_ticks,
                "sim_time_s": n_ticks / hz,
                "ticks_per_s": round(best_world),
                "harness_ticks_per_s": round(best_harness),
                "real_time_factor": round(best_world / hz),
                "target_ticks_per_s": 20000,
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
