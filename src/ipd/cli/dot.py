"""``ipd dot``: a tree with each node's status as Graphviz dot, svg or png.

Three sources: a recorded trace at a tick (``--trace FILE --tick N`` or ``--at SECONDS``), the running
service's status page (``--live HOST:PORT`` fetches its ``/tree.dot``), or the bare structure of a
behaviour's tree (``--behavior ascend|descend --stairs RISE,RUN,STEPS,HEADING``).
"""

from __future__ import annotations

import argparse
import sys
import urllib.error
import urllib.request
from typing import Any

from ipd.cli import UsageError
from ipd.cli import args as kinds
from ipd.cli.args import output_file

DEFAULT_STAIRS = "7,11,5,0"
DOT_FORMATS = ("dot", "svg", "png")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--trace", metavar="FILE", help="a recorded trace (ipd run/sim --record)")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--tick", type=kinds.tick, metavar="N", help="the trace's tick N (default: the last)")
    when.add_argument(
        "--at", type=kinds.time_s, metavar="SECONDS", help="the trace's last tick at or before SECONDS"
    )
    p.add_argument("--live", metavar="HOST:PORT", help="the running service's status page (its /tree.dot)")
    p.add_argument("--behavior", choices=("ascend", "descend"), help="the bare tree of a behaviour")
    p.add_argument(
        "--stairs",
        metavar="RISE,RUN,STEPS,HEADING",
        type=kinds.stairs,
        default=DEFAULT_STAIRS,
        help=f"stairs for --behavior (in, in, count, deg); default {DEFAULT_STAIRS}",
    )
    p.add_argument(
        "--controller", choices=("thesis", "predictive"), default="predictive", help="halt controller"
    )
    p.add_argument("-o", "--output", metavar="FILE", help="write here (default stdout)")
    p.add_argument(
        "--format", choices=DOT_FORMATS, default=None, help="default: from -o's suffix (stdout: dot)"
    )


def _from_trace(args: argparse.Namespace) -> str:
    from ipd.cli import load_trace_file
    from ipd.observe.dot import legend_title, tree_dot

    trace = load_trace_file("dot", args.trace)
    ticks = trace.ticks
    if args.tick is not None:
        chosen = [t for t in ticks if t.tick == args.tick]
        if not chosen:
            raise UsageError(f"{args.trace}: no tick {args.tick} (ticks {ticks[0].tick}..{ticks[-1].tick})")
        item = chosen[0]
    elif args.at is not None:
        before = [t for t in ticks if t.t <= args.at]
        if not before:
            raise UsageError(f"{args.trace}: nothing at or before {args.at:g} s (starts at {ticks[0].t:g} s)")
        item = before[-1]
    else:
        item = ticks[-1]
    rows: list[dict[str, Any]] = trace.tree_rows(item)  # folded from the trace's tree lines (v2)
    return tree_dot(rows, title=legend_title(item.line))


def _from_live(address: str) -> str:
    url = f"http://{address}/tree.dot"
    try:
        with urllib.request.urlopen(url, timeout=5) as reply:
            return reply.read().decode("utf-8")
    except (urllib.error.URLError, OSError, ValueError) as exc:
        reason = getattr(exc, "reason", exc)
        raise UsageError(f"--live {address}: cannot fetch {url}: {reason}") from None


def _bare(args: argparse.Namespace) -> str:
    from ipd.observe.dot import bare_rows, tree_dot

    params = args.stairs
    rows = bare_rows(args.behavior, params, controller=args.controller)
    title = f"Set Behavior {1 if args.behavior == 'ascend' else 2}: {args.behavior} (structure)"
    return tree_dot(rows, title=title)


def run(args: argparse.Namespace) -> int:
    from ipd.observe.dot import GraphvizMissing, render

    sources = [s for s in ("trace", "live", "behavior") if getattr(args, s)]
    if len(sources) != 1:
        raise UsageError("give exactly one of --trace FILE, --live HOST:PORT or --behavior ascend|descend")
    if (args.tick is not None or args.at is not None) and not args.trace:
        raise UsageError("--tick and --at choose a tick of --trace FILE")
    output, fmt = (
        output_file(args.output, DOT_FORMATS, args.format) if args.output else (None, args.format or "dot")
    )
    if args.trace:
        text = _from_trace(args)
    elif args.live:
        text = _from_live(args.live)
    else:
        text = _bare(args)
    try:
        data = render(text, fmt)
    except GraphvizMissing as exc:
        raise UsageError(str(exc)) from None
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if output is not None:
        try:
            output.write_bytes(data)
        except OSError as exc:
            raise UsageError(f"-o {args.output}: {exc.strerror or exc}") from None
    elif fmt == "png":
        sys.stdout.buffer.write(data)
    else:
        sys.stdout.write(data.decode("utf-8"))
    return 0
