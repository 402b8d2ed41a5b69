"""``ipd replay TRACE``: re-execute a recorded trace through the controller and compare, tick by tick.

Exit 0 when every tick's outputs match the recording, 1 at the first tick that differs (printed
with what differs), 2 for a trace that cannot be read (one line naming the file and line). A raw
sensor log (CSV or JSON lines, ``docs/replay.md``) is replayed with ``--behavior`` and ``--stairs``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable, Iterator
from typing import Any

from ipd.cli import UsageError
from ipd.cli import args as kinds
from ipd.trees import TREES_REVISION


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("trace", metavar="TRACE", help="a trace (ipd run/sim --record), or a raw sensor log")
    p.add_argument("--until", type=kinds.time_s, metavar="SECONDS", help="stop after the tick at this time")
    p.add_argument(
        "--compare",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="compare every tick's outputs and tree statuses with the recording (default on)",
    )
    p.add_argument("--behavior", choices=("ascend", "descend"), help="raw sensor logs: the behaviour to run")
    p.add_argument(
        "--stairs",
        type=kinds.stairs,
        metavar="RISE,RUN,STEPS,HEADING",
        help="raw sensor logs: the stairs commanded",
    )
    p.add_argument(
        "--controller", choices=("thesis", "predictive"), default="predictive", help="raw logs only"
    )
    p.add_argument(
        "--record",
        metavar="FILE",
        help="write the re-execution as a trace: a raw log's run, or a trace recorded by earlier trees "
        "converted to today's (its inputs kept, its outputs re-derived; docs/trace_format.md)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace a file already at --record FILE")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: only when stderr is a terminal and not --json)",
    )


@contextlib.contextmanager
def progress_bar(show: bool, total: int, label: str) -> Iterator[Callable[[int], None] | None]:
    """A rich progress bar on stderr, or nothing (never on stdout, so --json output stays clean)."""
    if not show:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=total)
        pending = [0]

        def advance(n: int) -> None:
            pending[0] += n
            if pending[0] >= 200:  # redraws are costly; the bar refreshes on its own clock anyway
                bar.advance(task, pending[0])
                pending[0] = 0

        yield advance


def _show_progress(args: argparse.Namespace) -> bool:
    if args.progress is not None:
        return bool(args.progress)
    return sys.stderr.isatty() and not args.json


def _text_difference(first: dict[str, Any]) -> str:
    lines = [f"tick {first['tick']} (t = {first['t']:.3f} s, {first['where']}) differs from the recording:"]
    for d in first["differences"]:
        lines.append(
            f"  {d['what']}: recorded {json.dumps(d['recorded'])}, replayed {json.dumps(d['replayed'])}"
        )
    return "\n".join(lines)


def _replay_trace(args: argparse.Namespace) -> int:
    from ipd.cli import load_trace_file
    from ipd.observe.replay import replay_trace
    from ipd.service.trace import TraceError

    if args.behavior or args.stairs:
        raise UsageError("--behavior and --stairs are for raw sensor logs; a trace carries its own")
    trace = load_trace_file("replay", args.trace)
    first = trace.ticks[0].tick
    if first != 0 or trace.header.get("part", 0) != 0:
        # Rotation deleted the head: the controller's state at tick K is nowhere in the trace, so
        # re-executing from there could only report false differences.
        raise UsageError(
            f"{args.trace}: the trace starts at tick {first} (rotation deleted the parts before it); "
            "replay needs the first state, tick 0"
        )
    if args.record:
        return _convert(args, trace)
    try:
        with progress_bar(_show_progress(args), len(trace.ticks), "replay") as advance:
            report = replay_trace(trace, until=args.until, compare=args.compare, progress=advance)
    except TraceError as exc:
        raise UsageError(str(exc)) from None
    if report.first_difference is not None and report.recorded_revision != TREES_REVISION:
        print(
            f"ipd replay: {args.trace} was recorded by tree revision {report.recorded_revision}; today's "
            f"trees are revision {TREES_REVISION} and decide differently. `ipd replay {args.trace} --record "
            "NEW.jsonl` converts it (docs/trace_format.md, tree revisions)",
            file=sys.stderr,
        )
    if args.json:
        print(json.dumps(report.as_json(), allow_nan=False))
    elif report.first_difference is not None:
        print(_text_difference(report.first_difference))
    else:
        verdict = "identical to the recording" if report.compared else "not compared"
        print(
            f"replayed {report.ticks} ticks ({report.t_start:.2f}-{report.t_end:.2f} s): {verdict}; "
            f"final state {report.final_state}; {report.speed_x:.0f}x real time"
        )
    return 0 if report.identical else 1


def _convert(args: argparse.Namespace, trace: Any) -> int:
    """``--record`` on a trace: the converter to today's trees (``ipd.observe.replay.convert_trace``)."""
    from ipd.observe.replay import convert_trace
    from ipd.service.trace import TraceError, trace_parts

    if args.until is not None:
        raise UsageError("--until does not apply to converting a trace: the whole trace is converted")
    out, _ = kinds.output_file(args.record, kinds.TRACE_FORMATS, flag="--record")
    if out.resolve() in {p.resolve() for p in trace_parts(args.trace) if p.exists()}:
        raise UsageError(f"--record {args.record}: that is the trace being converted; name another file")
    if not args.overwrite and (taken := [p for p in trace_parts(out) if p.exists()]):
        raise UsageError(f"--record {args.record}: {taken[0]} exists; give --overwrite to replace it")
    try:
        done = convert_trace(trace, out, overwrite=True)
    except TraceError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--record {args.record}: {exc.strerror or exc}") from None
    if args.json:
        print(json.dumps(done.as_json(), allow_nan=False))
    else:
        change = done.first_command_change
        since = "every command as recorded"
        if change is not None:
            since = f"commands differ from tick {change['tick']}"
        print(
            f"converted {done.ticks} ticks from tree revision {done.from_revision} to {TREES_REVISION} "
            f"into {done.output}: {since}"
        )
    return 0


def _replay_raw(args: argparse.Namespace) -> int:
    from ipd.observe.replay import load_raw_log, replay_raw
    from ipd.service.closed_loop import ClosedLoopError
    from ipd.service.trace import TraceError

    if not (args.behavior and args.stairs):
        raise UsageError(f"{args.trace} is a raw sensor log: give --behavior ascend|descend and --stairs")
    params = args.stairs
    if args.record:
        out, _ = kinds.output_file(args.record, kinds.TRACE_FORMATS, flag="--record")
        if not args.overwrite and out.exists():
            raise UsageError(f"--record {args.record}: the file exists; give --overwrite to replace it")
    try:
        frames = load_raw_log(args.trace)
        with progress_bar(_show_progress(args), len(frames), "replay") as advance:
            result = replay_raw(
                frames,
                args.behavior,
                params,
                log=args.trace,
                controller=args.controller,
                until=args.until,
                record=args.record,
                progress=advance,
            )
    except (TraceError, ClosedLoopError) as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--record {args.record}: {exc.strerror or exc}") from None
    out = result.as_json()
    if args.json:
        print(json.dumps(out, allow_nan=False))
    else:
        print(
            f"{args.behavior} over {result.ticks} logged ticks (to {result.t_end:.2f} s): "
            f"{out['result'] or 'not finished'}, steps counted {result.steps_counted}, "
            f"state {result.final_state}"
        )
        for stage in result.stages:
            print(f"  {stage['t']:8.2f} s  stage {stage['stage']}: {stage['name']}")
        for why in result.refused:
            print(f"  refused: {why}")
    # Like ``ipd sim``: 0 only when the behaviour succeeded (a failure, a refusal, or a log that ends
    # before the behaviour does, is 1).
    return 0 if out["result"] == "SUCCESS" else 1


def run(args: argparse.Namespace) -> int:
    from ipd.observe.replay import sniff
    from ipd.service.trace import TraceError

    try:
        kind = sniff(args.trace)
    except TraceError as exc:
        raise UsageError(str(exc)) from None
    return _replay_trace(args) if kind == "trace" else _replay_raw(args)
