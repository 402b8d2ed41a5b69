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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ipd.cli import UsageError

FORMATS = ("mcap",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("trace", metavar="TRACE", help="a trace (ipd run/sim --record)")
    p.add_argument("-o", "--output", metavar="FILE.mcap", required=True, help="the file to write")
    p.add_argument(
        "--format", choices=FORMATS, default=None, help="the output format (default: from the suffix)"
    )
    p.add_argument("--json", action="store_true", help="print the export's figures as one JSON object")


def output_format(path: str, given: str | None) -> str:
    """The format of ``path`` by the rule above (``ipd.cli.args.output_file``, every verb's); a
    UsageError for a path that breaks it."""
    from ipd.cli.args import output_file

    return output_file(path, FORMATS, given)[1]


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
    out = Path(args.output)
    existed = out.exists()
    try:
        report = export_mcap(args.trace, args.output)
    except (TraceError, OSError, UnicodeDecodeError) as exc:
        if not existed and out.is_file():  # no half-written file left behind (never a device)
            out.unlink()
        if isinstance(exc, TraceError):
            raise UsageError(str(exc)) from None
        if isinstance(exc, UnicodeDecodeError):
            raise UsageError(f"{args.trace}: not a text file (a trace is JSON lines)") from None
        raise UsageError(f"-o {args.output}: {exc.strerror or exc}") from None
    figures = report.as_json()
    if args.json:
        print(json.dumps(figures))
    else:
        f = figures
        print(
            f"{f['output']}: {f['ticks']} ticks ({f['duration_s']:.1f} s), {f['messages']} messages, "
            f"{f['bytes'] / 1e6:.2f} MB; world's truth: {f['truth']}"
        )
    if report.truth.startswith("to tick"):
        print(
            f"ipd export: the re-simulated world differs from the recording at {report.truth[3:]} "
            "(a disturbance the header does not name); /ipd/truth stops there",
            file=sys.stderr,
        )
    return 0


# ------------------------------------------------------------------ --foxglove HOST:PORT (run and sim)
FOXGLOVE_HELP = "serve the live channels over the Foxglove WebSocket protocol here (docs/foxglove.md)"


def _bind(spec: str) -> tuple[str, int]:
    from ipd.service.hostport import parse_host_port

    try:
        import websockets  # noqa: F401
    except ModuleNotFoundError:
        raise UsageError("--foxglove needs websockets: pip install 'ipd[foxglove]'") from None
    try:
        return parse_host_port(spec)
    except ValueError as exc:
        raise UsageError(f"--foxglove: {exc}") from None


def foxglove_observer(spec: str, service: Any, world: dict[str, Any]) -> Any:
    """``ipd run --foxglove``: the live server for ``service`` (appended to its observers)."""
    from ipd.observe.foxglove_live import FoxgloveServer

    host, port = _bind(spec)
    c = service.controller
    header = {"profile": c.profile.name, "tick_s": c.profile.tick_s, **world}
    hardware = service.hardware
    truth = (lambda: hardware.truth) if hasattr(hardware, "truth") else None
    return FoxgloveServer(host, port, header, profile=c.profile, truth=truth)


def foxglove_simulator(spec: str, record: str | None) -> Callable[..., dict[str, Any]]:
    """``ipd sim --foxglove``: the recorded climb of ``ipd sim --record``, ticked in real time with the
    live server (``ipd.observe.foxglove_live.run_live_sim``); errors are one-line usage errors."""
    from ipd.observe.foxglove_live import run_live_sim
    from ipd.observe.status_http import StatusBindError
    from ipd.service.recording import RecordingError

    host, port = _bind(spec)

    def announce(bound: str) -> None:
        print(f"ipd sim: Foxglove WebSocket on ws://{bound}", file=sys.stderr, flush=True)

    def simulate(direction: str, params: Any, **kwargs: Any) -> dict[str, Any]:
        try:
            return run_live_sim(direction, params, host, port, record=record, on_bound=announce, **kwargs)
        except StatusBindError as exc:
            raise UsageError(str(exc)) from None
        except RecordingError as exc:
            raise UsageError(f"--foxglove: {exc}") from None
        except OSError as exc:
            raise UsageError(f"--record {record}: {exc.strerror or exc}") from None

    return simulate
