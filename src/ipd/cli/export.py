"""``ipd export TRACE -o climb.mcap``: a recorded trace as an MCAP file for Foxglove and PlotJuggler
(``ipd.observe.export``; channels in docs/foxglove.md).

Output path rule: the format is the file's suffix (``.mcap``), or ``--format mcap`` for any other
name; the parent directory must exist (it is not created). A bad path or trace is one line on stderr
and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ipd.cli import UsageError

FORMATS = ("mcap",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("trace", metavar="TRACE", help="a trace (ipd run/sim --record)")
    p.add_argument("-o", "--output", metavar="FILE.mcap", required=True, help="the file to write")
    p.add_argument("--format", choices=FORMATS, default=None, help="the output format (default: from the suffix)")
    p.add_argument("--json", action="store_true", help="print the export's figures as one JSON object")


def output_format(path: str, given: str | None) -> str:
    """The format of ``path`` by the rule above; a UsageError for a path that breaks it."""
    out = Path(path)
    if given is None:
        suffix = out.suffix.lower().lstrip(".")
        if suffix not in FORMATS:
            raise UsageError(f"-o {path}: the suffix must be .mcap (or give --format mcap)")
        given = suffix
    if out.is_dir():
        raise UsageError(f"-o {path}: is a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"-o {path}: no directory {parent}")
    return given


def run(args: argparse.Namespace) -> int:
    output_format(args.output, args.format)
    try:
        import mcap  # noqa: F401
    except ModuleNotFoundError:
        raise UsageError("export needs mcap: pip install 'ipd[foxglove]'") from None
    from ipd.observe.export import export_mcap
    from ipd.service.trace import TraceError

    if Path(args.output).resolve() == Path(args.trace).resolve():
        raise UsageError(f"-o {args.output}: is the trace itself")
    try:
        report = export_mcap(args.trace, args.output)
    except TraceError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"-o {args.output}: {exc.strerror or exc}") from None
    out = report.as_json()
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"{out['output']}: {out['ticks']} ticks ({out['duration_s']:.1f} s), {out['messages']} messages, "
            f"{out['bytes'] / 1e6:.2f} MB; world's truth: {out['truth']}"
        )
    if report.truth.startswith("to tick"):
        print(
            f"ipd export: the re-simulated world differs from the recording at {report.truth[3:]} "
            "(a disturbance the header does not name); /ipd/truth stops there",
            file=sys.stderr,
        )
    return 0
