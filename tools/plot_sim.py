"""Draw a simulated climb: the stair profile, chassis poses along the way, the IR readings.

    .venv/bin/python tools/plot_sim.py [--direction ascend|descend] [--rise 7 --run 11 --steps 12]
        [--seed 0] [--slip-at STEP] [--out sim_climb.png]

Drives the robot with the scripted climber (hardware/sim/scripted.py); needs matplotlib (the
``plot`` extra). Prints one JSON object: the PNG path and the run's ground-truth summary.
"""

from __future__ import annotations

import argparse
import json

from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import LinearSlip, SimulatedRobot
from ipd.hardware.sim.scripted import ScriptedClimber


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--direction", choices=["ascend", "descend"], default="ascend")
    ap.add_argument("--rise", type=float, default=7.0)
    ap.add_argument("--run", type=float, default=11.0)
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--slip-at", type=int, default=None, help="slide back 2 steps at this step")
    ap.add_argument("--every", type=float, default=2.0, help="seconds between drawn poses")
    ap.add_argument("--out", default="sim_climb.png")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    params = StairParams(args.rise, args.run, args.steps)
    dist = [LinearSlip(2, at_step=args.slip_at)] if args.slip_at else []
    robot = SimulatedRobot(params, args.direction, seed=args.seed, disturbances=dist)
    climber = ScriptedClimber(robot, catch_at=params.steps)
    poses: list[tuple[float, list[tuple[float, float]], list]] = []
    every = max(1, round(args.every * robot.profile.tick_hz))
    ticks = []
    hz = robot.profile.tick_hz
    for i in range(round(200 * hz)):
        t = i / hz
        frame = robot.read(t)
        truth = robot.truth
        cmd = climber(frame, truth)
        robot.write(cmd, t)
        ticks.append((frame, truth))
        if i % every == 0:
            poses.append((t, robot.pose_points(), robot.ir_beams()))
        if climber.phase == "done":
            break

    fig, (ax, ax_ir) = plt.subplots(2, 1, figsize=(12, 8), gridspec_kw={"height_ratios": [3, 2]})
    st = robot.stair
    xs = [min(p[0] for _, pts, _ in poses for p in pts) - 10, st.x0_in]
    zs = [0.0, 0.0]
    for k in range(1, st.steps + 1):
        nx, nz = st.nosing(k)
        xs += [nx, nx]
        zs += [nz - st.rise_in, nz]
        if k < st.steps:
            xs.append(nx + st.run_in)
            zs.append(nz)
    xs.append(max(p[0] for _, pts, _ in poses for p in pts) + 10)
    zs.append(st.landing_z_in)
    ax.fill_between(xs, zs, -5, step=None, color="0.85")
    ax.plot(xs, zs, color="0.3", lw=1)
    cmap = plt.get_cmap("viridis")
    for j, (_t, pts, beams) in enumerate(poses):
        c = cmap(j / max(1, len(poses) - 1))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "-o", color=c, ms=2, lw=1.2)
        px, pz, dx, dz = beams[0]
        ax.plot([px, px + dx * 4], [pz, pz + dz * 4], color="red", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x along the flight axis (in)")
    ax.set_ylabel("z (in)")
    ax.set_title(f"{args.direction}: {params.steps} x {params.rise_in}/{params.run_in} in, seed {args.seed}")
    t = [f.t for f, _ in ticks]
    ax_ir.plot(t, [f.ir_front_adc for f, _ in ticks], label="IR front (counts)")
    ax_ir.plot(t, [f.ir_rear_adc for f, _ in ticks], label="IR rear (counts)")
    ax2 = ax_ir.twinx()
    ax2.plot(t, [tr.ir_nosings_passed for _, tr in ticks], color="k", lw=1, label="true nosings passed")
    ax2.plot(t, [tr.pitch_deg for _, tr in ticks], color="purple", lw=0.8, ls="--", label="pitch (deg)")
    ax_ir.set_xlabel("t (s)")
    ax_ir.legend(loc="upper left")
    ax2.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    truth = robot.truth
    summary = {
        "png": args.out,
        "ticks": len(ticks),
        "left_stairs": truth.left_stairs,
        "nosings_passed": truth.nosings_passed,
        "hazards": [h.kind for h in truth.hazards],
    }
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
