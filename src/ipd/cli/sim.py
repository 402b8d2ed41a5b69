"""``ipd sim ascend|descend``: one whole behaviour in the simulated stair world.

``--slip`` (repeatable) scripts a disturbance, triggered when the front axle reaches nosing STEP or,
with ``@``, at time T seconds:

* ``yaw:STEP:DEG`` / ``yaw@T:DEG``: a heading kick of DEG degrees (+ clockwise);
* ``back:STEP:STEPS`` / ``back@T:STEPS``: a slide of STEPS steps down the flight.
"""

from __future__ import annotations

import argparse
import json

from ipd.cli import UsageError
from ipd.cli import args as kinds


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("direction", choices=("ascend", "descend"))
    parser.add_argument("--rise", type=kinds.positive, required=True, help="rise of one step, in")
    parser.add_argument("--run", type=kinds.positive, required=True, help="run of one step, in")
    parser.add_argument("--steps", type=kinds.count, required=True, help="number of steps")
    parser.add_argument("--heading", type=kinds.heading_deg, required=True, help="stair heading, compass deg")
    parser.add_argument("--seed", type=kinds.seed, default=0)
    parser.add_argument(
        "--slip", action="append", default=[], metavar="SPEC", type=kinds.slip,
        help="yaw:STEP:DEG, yaw@T:DEG, back:STEP:STEPS or back@T:STEPS (repeatable)",
    )  # fmt: skip
    parser.add_argument("--controller", choices=("thesis", "predictive"), default="predictive")
    parser.add_argument(
        "--counter", choices=("estimator", "rules"), default=None,
        help="stair counter: the position estimator or issue 3's rules (default: the profile's)",
    )  # fmt: skip
    parser.add_argument(
        "--start-heading", type=kinds.heading_deg, default=None, help="robot heading at start, deg"
    )
    parser.add_argument(
        "--start-offset", type=kinds.start_offset_in, default=None, help="front axle to riser 1 / edge, in"
    )
    parser.add_argument(
        "--max-time", type=kinds.duration_s, default=None, help="give up after this many sim seconds"
    )
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument(
        "--record", metavar="FILE",
        help="run through the Controller and write its trace (docs/trace_format.md) for replay, dot, plot",
    )  # fmt: skip
    parser.add_argument(
        "--foxglove", metavar="HOST:PORT", help="watch it live in Foxglove, in real time (docs/foxglove.md)"
    )
    add_world_arguments(parser)
    parser.add_argument(
        "--video", metavar="FILE.gif|FILE.mp4", help="write a side-view animation of the true pose"
    )


# What a real flight adds (issue 12; IBC 1011.5.5: a nosing projects at most 1.25 in, radius at most
# 9/16 in); the texture's bound is a deep carpet's pile, 0.5 in RMS, ten times issue 12's envelope.
OVERHANG_MAX_IN = 1.25
NOSING_RADIUS_MAX_IN = 0.5625
TEXTURE_MAX_IN = 0.5


def add_world_arguments(parser: argparse.ArgumentParser) -> None:
    """``--world`` and the flight's surface options (docs/physics_world.md, docs/stair_counter.md)."""
    parser.add_argument("--world", choices=("kinematic", "physics"), default="kinematic")
    parser.add_argument(
        "--overhang", type=kinds.real(0.0, OVERHANG_MAX_IN, unit=" in"), default=0.0,
        help="nosing overhang past the riser, in (0-1.25), either world",
    )  # fmt: skip
    parser.add_argument(
        "--nosing-radius", type=kinds.real(0.0, NOSING_RADIUS_MAX_IN, unit=" in"), default=0.0,
        help="nosing rounding radius, in (0-0.5625), either world",
    )  # fmt: skip
    parser.add_argument(
        "--texture", type=kinds.real(0.0, TEXTURE_MAX_IN, unit=" in"), default=0.0,
        help="kinematic: surface texture fixed to the surface, RMS in (issue 12: 0-0.05), seeded by --seed",
    )  # fmt: skip
    parser.add_argument("--friction", type=float, default=None, help="physics: tread traction coefficient")
    parser.add_argument(
        "--open-side", choices=("left", "right", "both"), default=None, help="physics: no wall"
    )


def video_recorder(world: str):
    """The physics world through MuJoCo's offscreen renderer where this machine has a GL context;
    otherwise (and for the kinematic world) a matplotlib side view of the ground truth."""
    if world == "physics":
        from ipd.hardware.sim.physics import render

        if render.available():
            return render.MujocoVideo()
    from ipd.observe.side_view import SideViewRecorder

    return SideViewRecorder()


def stair_options(args: argparse.Namespace):
    """The physics world's ``StairOptions`` from the flags (None for the kinematic world); a bad
    value is a usage error."""
    if args.world != "physics":
        if args.friction is not None or args.open_side:
            raise UsageError("--friction and --open-side need --world physics")
        return None
    if args.texture:
        raise UsageError("--texture: the physics world has no surface texture (the kinematic world's)")
    from ipd.hardware.sim.physics import StairOptions

    kw: dict = {"overhang_in": args.overhang, "nosing_radius_in": args.nosing_radius}
    if args.friction is not None:
        kw["friction"] = args.friction
    if args.open_side in ("left", "both"):
        kw["left"] = "open"
    if args.open_side in ("right", "both"):
        kw["right"] = "open"
    try:
        return StairOptions(**kw)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def surface(args: argparse.Namespace):
    """The kinematic world's ``SurfaceSpec`` from the flags (None for the physics world or an
    ideal flight); the texture is seeded by ``--seed``, fixed to the surface."""
    if args.world != "kinematic":
        return None
    from ipd.service.simulate import kinematic_surface

    return kinematic_surface(args.seed, args.texture, args.overhang, args.nosing_radius)


def parse_slip(spec: str):
    """One ``--slip`` spec (checked by ``ipd.cli.args.slip``) -> a YawSlip or LinearSlip."""
    from ipd.hardware.sim.noise import parse_disturbance

    return parse_disturbance(spec)


def run(args: argparse.Namespace) -> int:
    from ipd.service.simulate import run_behavior

    # The world takes fractional inches; the controller is commanded whole ones (closed_loop).
    params = kinds.stair_params(args.rise, args.run, args.steps, args.heading)
    disturbances = [parse_slip(s) for s in args.slip]
    options = stair_options(args)
    if args.video and not args.video.endswith((".gif", ".mp4")):
        raise UsageError(f"--video {args.video}: expected a .gif or .mp4 file")
    simulate = run_behavior
    kwargs: dict = {
        "trace": args.record, "world": args.world, "stair_options": options, "surface": surface(args),
    }  # fmt: skip
    recorder = None
    if args.record:  # the same run through the same loop, its trace written too
        kinds.output_file(args.record, kinds.TRACE_FORMATS, flag="--record")
    if args.foxglove:  # the same recorded climb, ticked in real time with the live Foxglove channels
        from ipd.cli.export import foxglove_simulator

        if args.world != "kinematic":
            raise UsageError("--foxglove runs the kinematic world only")
        if kwargs["surface"] is not None:
            raise UsageError("--foxglove runs the ideal flight (no --texture, --overhang or --nosing-radius)")
        simulate = foxglove_simulator(args.foxglove, args.record)
        kwargs = {}
    if args.video:
        if args.foxglove:
            raise UsageError("--video and --foxglove: one at a time")
        recorder = video_recorder(args.world)
        kwargs["observer"] = recorder
    from dataclasses import replace

    from ipd.core.profile import ANDROS

    profile = ANDROS if args.counter is None else replace(ANDROS, counter=args.counter)
    try:
        summary = simulate(
            args.direction,
            params,
            profile=profile,
            seed=args.seed,
            controller=args.controller,
            disturbances=disturbances,
            start_heading_deg=args.start_heading,
            start_offset_in=args.start_offset,
            max_time_s=args.max_time,
            **kwargs,
        )
    except OSError as exc:
        raise UsageError(f"--record {args.record}: {exc.strerror or exc}") from None
    if recorder is not None:
        title = f"{args.direction} {args.steps} x {args.rise}/{args.run} in, {args.world} world"
        try:
            if hasattr(recorder, "write"):  # MuJoCo's renderer
                recorder.write(args.video)
                recorder.close()
            else:
                from ipd.observe.side_view import write_animation

                write_animation(recorder, args.video, title=title)
        except (OSError, ValueError) as exc:
            raise UsageError(f"--video {args.video}: {exc}") from None
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        s = summary
        head = f"{s['direction']} {s['steps']} steps, protocol {s['protocol']}: {s['result']}"
        print(f"{head} {s['reason']}".rstrip())
        geo = f"L {s['stair_length_in']:.1f} in, beta {s['pitch_deg']:.1f} deg"
        print(f"  {geo}, critical {s['critical_length_in']:.1f} in")
        print(f"  steps counted {s['steps_counted']}, true {s['steps_true']}; last stage {s['stage_name']!r}")
        print(
            f"  heading error {s['final_heading_error_deg']:+.1f} deg, max skew {s['max_skew_deg']:.1f} deg"
        )
        print(f"  hazards: {', '.join(h['kind'] for h in s['hazards']) or 'none'}")
        print(f"  {s['sim_time_s']:.1f} s simulated, {s['ticks']} ticks")
    return 0 if summary["result"] == "SUCCESS" else 1
