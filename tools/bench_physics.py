"""Speed of the physics world (issue 13 aims for >= 20x real time on a 12-step climb).

A whole 12-step ascent (7 in rise, 11 in run) under the scripted climber of hardware/sim/scripted.py,
printed as one JSON object: simulated seconds, wall seconds, CPU seconds of this process, and the
two ratios ``x_real_time`` (simulated / wall) and ``x_real_time_cpu`` (simulated / CPU: what one
free core gives, the figure to read on a shared machine), plus MuJoCo steps a second and the load
average while it ran. Best of ``--repeat`` runs.

    .venv/bin/python tools/bench_physics.py [--repeat 2] [--steps 12]
"""

from __future__ import annotations

import argparse
import json
import os
import time

from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim.physics import PhysicsRobot
from ipd.hardware.sim.physics.model import TIMESTEP_S
from ipd.hardware.sim.scripted import ScriptedClimber, run


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    params = StairParams(7.0, 11.0, args.steps, heading_deg=90.0)
    best: dict = {}
    for _ in range(args.repeat):
        t_build = time.perf_counter()
        robot = PhysicsRobot(params, "ascend", seed=args.seed)
        build_s = time.perf_counter() - t_build
        climber = ScriptedClimber(robot, catch_deg=-45.0)
        w0, c0 = time.perf_counter(), time.process_time()
        ticks = run(robot, climber, 40.0 + 10.0 * args.steps, until=lambda tr, c=climber: c.phase == "done")
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        sim = ticks[-1].frame.t
        result = {
            "steps": args.steps,
            "climbed": climber.phase == "done" and robot.truth.nosings_passed == args.steps,
            "sim_s": round(sim, 2),
            "wall_s": round(wall, 2),
            "cpu_s": round(cpu, 2),
            "x_real_time": round(sim / wall, 1),
            "x_real_time_cpu": round(sim / cpu, 1),
            "mujoco_steps_per_s_cpu": round(sim / TIMESTEP_S / cpu),
            "build_s": round(build_s, 2),
            "nv": int(robot.m.nv),
            "timestep_s": TIMESTEP_S,
            "load_average_1min": round(os.getloadavg()[0], 2),
            "cpus": os.cpu_count(),
        }
        if not best or result["x_real_time_cpu"] > best["x_real_time_cpu"]:
            best = result
    print(json.dumps(best))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
