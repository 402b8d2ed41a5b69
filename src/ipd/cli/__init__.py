"""The ``ipd`` command: one verb a module in this package, each exposing ``add_arguments`` and ``run``.

A verb's module is imported only when that verb runs, so ``ipd --help`` stays fast and a verb's
heavy dependencies (matplotlib, graphviz, a TUI) cost nothing elsewhere.
"""

from __future__ import annotations

import argparse
import importlib
import sys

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
    """``RISE,RUN,STEPS,HEADING`` (in, in, count, deg), the form every verb's ``--stairs`` takes,
    checked by ``StairParams.checked`` (with ``whole_inches`` where it becomes a Set Behavior)."""
    from ipd.core.stair_geometry import InvalidStairs, StairParams

    parts = text.split(",")
    if len(parts) != 4:
        raise UsageError(f"--stairs wants RISE,RUN,STEPS,HEADING, got {text!r}")
    try:
        rise, run, steps, heading = (float(p) for p in parts)
    except ValueError:
        raise UsageError(f"--stairs wants numbers, got {text!r}") from None
    try:
        return StairParams.checked(rise, run, steps, heading, whole_inches=whole_inches)
    except InvalidStairs as exc:
        raise UsageError(f"--stairs {text}: {exc}") from None


def _load(module: str):
    return importlib.import_module(f"ipd.cli.{module}")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(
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
                print(f"ipd: '{verb}' is not available in this build", file=sys.stderr)
                return 2
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return 2
    try:
        return int(_load(args._module).run(args) or 0)
    except UsageError as exc:
        print(f"ipd {args.verb}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
