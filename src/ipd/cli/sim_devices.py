"""``ipd sim-devices``: the simulated TCM2, sensor board and Andros link on pseudo-terminals.

Prints one JSON object with the pty paths (``compass``, ``sensor_board``, ``andros_link``, plus the
stair and seed), then serves in real time until SIGINT or SIGTERM, and exits 0. The simulated robot
acts on the control frames it receives on the Andros link pty.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys

from ipd.cli import args as kinds


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--direction", choices=["ascend", "descend"], default="ascend")
    parser.add_argument("--rise", type=kinds.positive, default=7.0, help="rise of one step, in (default 7)")
    parser.add_argument("--run", type=kinds.positive, default=11.0, help="run of one step, in (default 11)")
    parser.add_argument("--steps", type=kinds.count, default=12, help="number of steps (default 12)")
    parser.add_argument(
        "--heading", type=kinds.heading_deg, default=0.0, help="stair heading, deg (default 0)"
    )
    parser.add_argument("--start-heading", type=kinds.heading_deg, default=None, help="robot heading, deg")
    parser.add_argument(
        "--start-offset", type=kinds.start_offset_in, default=24.0, help="front axle to riser 1 / edge, in"
    )
    parser.add_argument("--seed", type=kinds.seed, default=0)
    parser.add_argument("--clean", action="store_true", help="no sensor noise")


def run(args: argparse.Namespace) -> int:
    from ipd.hardware.sim import SimNoise, SimulatedRobot
    from ipd.hardware.sim.devices import SimDevices

    params = kinds.stair_params(args.rise, args.run, args.steps, args.heading)
    robot = SimulatedRobot(
        params,
        args.direction,
        seed=args.seed,
        start_offset_in=args.start_offset,
        start_heading_deg=args.start_heading,
        noise=SimNoise.none() if args.clean else SimNoise(),
    )
    devices = SimDevices(robot)
    stop = [False]

    def _stop(signum, frame) -> None:
        stop[0] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    info = {
        **devices.paths(),
        "direction": args.direction,
        "seed": args.seed,
        "tick_hz": robot.profile.tick_hz,
    }
    print(json.dumps(info), flush=True)
    try:
        ticks = devices.serve(stop)
    finally:
        devices.close()
    print(json.dumps({"ticks": ticks, "commands": devices.commands}), file=sys.stderr, flush=True)
    return 0
