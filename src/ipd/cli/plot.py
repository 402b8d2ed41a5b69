"""``ipd plot TRACE -o FILE.png``: a recorded trace on one time axis (IR, derivatives, heading,
flippers, wrench, state and stage timeline; ``ipd.observe.plot``)."""

from __future__ import annotations

import argparse

from ipd.cli import UsageError
from ipd.cli import args as kinds
from ipd.cli.args import output_file


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("trace", metavar="TRACE", help="a trace (ipd run/sim --record)")
    p.add_argument("-o", "--output", metavar="FILE.png", required=True, help="the picture to write")
    p.add_argument("--format", choices=PLOT_FORMATS, default=None, help="default: from -o's suffix")
    p.add_argument(
        "--from", dest="t_from", type=kinds.time_s, metavar="SECONDS", help="start of the time axis"
    )
    p.add_argument("--until", type=kinds.time_s, metavar="SECONDS", help="end of the time axis")
    p.add_argument("--dpi", type=kinds.dpi, default=90)


PLOT_FORMATS = ("png", "svg", "pdf")


def run(args: argparse.Namespace) -> int:
    try:
        import matplotlib  # noqa: F401
    except ModuleNotFoundError:
        raise UsageError("plot needs matplotlib: pip install 'ipd[plot]'") from None
    from ipd.cli import load_trace_file
    from ipd.observe.plot import plot_trace
    from ipd.observe.replay import profile_of
    from ipd.service.trace import TraceError

    output, fmt = output_file(args.output, PLOT_FORMATS, args.format)
    trace = load_trace_file("plot", args.trace)
    try:
        profile = profile_of(trace.header)
    except TraceError as exc:
        raise UsageError(str(exc)) from None
    lines = [
        {**tick.line, "tree": rows}  # the tree's rows folded back from the trace's tree lines (v2)
        for tick, rows in zip(trace.ticks, trace.each_tree_rows(), strict=True)
        if (args.t_from is None or tick.t >= args.t_from) and (args.until is None or tick.t <= args.until)
    ]
    if not lines:
        raise UsageError(f"{args.trace}: no ticks between --from and --until")
    h = trace.header
    what = h.get("behaviour") or "run"
    stairs = h.get("stairs") or {}
    title = f"{args.trace}: {what}" + (
        f", {stairs.get('steps')} steps of {stairs.get('rise_in'):g} x {stairs.get('run_in'):g} in"
        if stairs
        else ""
    )
    try:
        plot_trace(lines, output, profile=profile, title=title, dpi=args.dpi, fmt=fmt)
    except (OSError, ValueError) as exc:
        raise UsageError(f"-o {args.output}: {exc}") from None
    return 0
