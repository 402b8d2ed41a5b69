"""The ``ipd`` command: one verb a module in this package, each exposing ``add_arguments`` and ``run``.

A verb's module is imported only when that verb runs, so ``ipd --help`` stays fast and a verb's
heavy dependencies (matplotlib, graphviz, a TUI) cost nothing elsewhere.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

# verb -> (module in ipd.cli, one-line help)
VERBS: dict[str, tuple[str, str]] = {
    "run": ("run", "run the controller service (simulated robot and staircase by default)"),
    "send": ("send", "OCU client: send a JAUS command to the service and print the reply as JSON"),
    "stairs": ("stairs", "run the stair counter over a logged IR trace (CSV)"),
    "sim": ("sim", "run one whole behaviour in the simulated world"),
    "sim-devices": ("sim_devices", "serve the simulated TCM2, sensor board and Andros link on ptys"),
    "replay": ("replay", "feed a recorded trace back through the controller and compare"),
    "dot": ("dot", "render a tree with each node's status as Graphviz dot/svg/png"),
    "plot": ("plot", "plot a trace: IR, derivatives, heading, flippers, wrench, stages"),
    "export": ("export", "write a trace as an MCAP file for Foxglove (docs/foxglove.md)"),
    "ocu": ("ocu", "terminal operator console"),
    "campaign": ("campaign", "Monte Carlo campaign of simulated climbs"),
}


class UsageError(Exception):
    """A user mistake a verb reports as one line and exit code 2."""


def parse_stairs(text: str, *, whole_inches: bool = False):
    """``RISE,RUN,STEPS,HEADING`` -> StairParams (``ipd.cli.args.stairs``, checked by
    ``StairParams.checked``, with ``whole_inches`` where it becomes a Set Behavior), as a usage error."""
    from ipd.cli.args import ArgError, stairs, whole_inch_stairs

    try:
        return (whole_inch_stairs if whole_inches else stairs)(text)
    except ArgError as exc:
        raise UsageError(f"--stairs {exc}") from None


class Parser(argparse.ArgumentParser):
    """argparse with the one-line error every verb gives: ``ipd VERB: what is wrong``, exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {' '.join(message.split())} (see {self.prog} --help)\n")


def load_trace_file(verb: str, path: str):
    """A recorded trace for ``verb`` (replay, dot, plot): a bad one is a one-line usage error; what
    reading left out (a last line cut short by a crash, a full disk or a kill) is said on stderr."""
    from ipd.observe.replay import load_trace
    from ipd.service.trace import TraceError

    try:
        trace = load_trace(path)
    except TraceError as exc:
        raise UsageError(str(exc)) from None
    for note in trace.dropped:
        print(f"ipd {verb}: {note}", file=sys.stderr)
    return trace


def _load(module: str):
    return importlib.import_module(f"ipd.cli.{module}")


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments of ``ipd VERB ...``, every value checked (``ipd.cli.args``); a bad one exits 2
    with one line (SystemExit), as ``--help`` exits 0."""
    parser = Parser(
        prog="ipd",
        description="The Intelligent Primitive Driver: JAUS component 99, assisted stair climbing.",
        epilog="'ipd VERB --help' lists a verb's options.",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    chosen = argv[0] if argv else None
    for verb, (module, help_text) in VERBS.items():
        p = sub.add_parser(verb, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        if verb == chosen:
            try:
                _load(module).add_arguments(p)
            except ModuleNotFoundError as exc:  # a verb not built yet
                if exc.name != f"ipd.cli.{module}":
                    raise
                parser.exit(2, f"ipd: '{verb}' is not available in this build\n")
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        parser.exit(2)
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = parse(argv)
    except SystemExit as exc:
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    try:
        return int(_load(args._module).run(args) or 0)
    except UsageError as exc:
        print(f"ipd {args.verb}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
