"""``ipd campaign``: a Monte Carlo campaign of simulated climbs (issue 8), see docs/CAMPAIGN.md.

Writes ``DIR/runs.jsonl`` (one JSON line per run, in completion order, flushed as each completes) and
``DIR/summary.json``; prints one line. A progress bar goes to stderr when stderr is a terminal, never
into piped output. Exit 0 when every run succeeded, 1 when some failed, 2 on bad arguments; stopped
by SIGINT (130) or SIGTERM (143), it writes the summary of the runs that finished. A run whose worker
process dies is an ERROR run (the local pool replaces the worker), not the end of the campaign.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Any

from ipd.cli import UsageError
from ipd.cli import args as kinds
from ipd.cli.args import output_folder

DEFAULT_OUT = "out/campaign"  # created with its parent; a folder given with --out needs its parent
_STEPS = re.compile(r"^\s*(\d+)\s*-\s*(\d+)\s*$")


def steps_range(text: str) -> tuple[int, int]:
    """``--steps LO-HI``: whole numbers with LO <= HI, within what Set Behavior accepts."""
    from ipd.core.stair_geometry import STEPS

    m = _STEPS.match(text)
    if m is None:
        raise kinds.ArgError(f"{text!r} is not LO-HI (two whole numbers of steps, e.g. 2-60)")
    lo, hi = int(m.group(1)), int(m.group(2))
    if not STEPS[0] <= lo <= hi <= STEPS[1]:
        raise kinds.ArgError(f"{text!r}: want {STEPS[0]} <= LO <= HI <= {STEPS[1]}")
    return lo, hi


_DASK = re.compile(r"^dask://([A-Za-z0-9_.\-]+|\[[0-9a-fA-F:]+\]):(\d{1,5})$")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ipd.lab.campaign import DEFAULT_SLIP_RATE, STEPS

    parser.add_argument("--runs", type=kinds.count, required=True, help="number of runs")
    parser.add_argument("--seed", type=kinds.seed, required=True, help="campaign seed (>= 0)")
    parser.add_argument(
        "--workers",
        type=kinds.count,
        default=os.cpu_count() or 1,
        help="local worker processes (default: CPUs)",
    )
    parser.add_argument(
        "--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--executor", default="local", metavar="local|dask://HOST:PORT",
        help="local processes (default) or a Dask distributed scheduler",
    )  # fmt: skip
    parser.add_argument(
        "--slip-rate", type=kinds.probability, default=DEFAULT_SLIP_RATE, metavar="P",
        help=f"per run, chance of a yaw slip and, independently, of a slide down the flight "
        f"(default {DEFAULT_SLIP_RATE})",
    )  # fmt: skip
    parser.add_argument(
        "--steps", type=steps_range, default=STEPS, metavar="LO-HI",
        help=f"steps of a flight, drawn uniformly, inclusive (default {STEPS[0]}-{STEPS[1]}, issue 12; "
        "2-20 is issue 8's draw); only the step count changes with it",
    )  # fmt: skip
    parser.add_argument("--controller", choices=("thesis", "predictive"), default="predictive")
    parser.add_argument(
        "--counter", choices=("estimator", "rules"), default=None,
        help="stair counter (default: the profile's; each run's reproduce line names it)",
    )  # fmt: skip
    parser.add_argument(
        "--ideal-surface", action="store_true",
        help="no overhang, rounding or texture drawn (the flights of the campaigns before issue 12's draws)",
    )  # fmt: skip
    parser.add_argument(
        "--world", choices=("kinematic", "physics"), default="kinematic",
        help="the kinematic world or world B on MuJoCo (docs/physics_world.md)",
    )  # fmt: skip
    parser.add_argument(
        "--connect-timeout",
        type=kinds.duration_s,
        default=10.0,
        metavar="S",
        help="dask: give up reaching the scheduler",
    )


def _check(args: argparse.Namespace) -> None:
    if args.runs < 1:
        raise UsageError(f"--runs must be at least 1, not {args.runs}")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, not {args.seed}")
    if args.workers < 1:
        raise UsageError(f"--workers must be at least 1, not {args.workers}")
    if not 0.0 <= args.slip_rate <= 1.0:
        raise UsageError(f"--slip-rate must be in [0, 1], not {args.slip_rate}")
    if args.executor != "local" and not _DASK.match(args.executor):
        raise UsageError(f"bad --executor {args.executor!r}: expected 'local' or dask://HOST:PORT")
    if not args.connect_timeout > 0:
        raise UsageError(f"--connect-timeout must be positive, not {args.connect_timeout}")


@contextmanager
def _executor(spec: str, workers: int, timeout_s: float) -> Iterator[Executor]:
    """Local processes, or a Dask distributed Client's concurrent.futures face."""
    if spec == "local":
        from ipd.lab.campaign import LocalPool

        pool = LocalPool(max_workers=workers)
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--executor dask:// needs the dask extra: pip install 'ipd[dask]'") from None
    m = _DASK.match(spec)
    assert m is not None
    address = f"tcp://{m.group(1)}:{m.group(2)}"
    try:
        client = Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"--executor {spec}: cannot reach the scheduler ({exc})".splitlines()[0]) from None
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C is: a campaign started in the background from a non-interactive
    shell ignores SIGINT, and ``kill``, systemd and batch schedulers send SIGTERM."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise _Terminated


@contextmanager
def _stopped_by_sigterm() -> Iterator[None]:
    """While the runs run, SIGTERM stops the campaign like Ctrl-C (the summary of what finished)."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread (in-process callers): leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def _progress(total: int) -> Iterator[Callable[[dict[str, Any]], None]]:
    """A rich progress bar on stderr when it is a terminal; otherwise nothing is drawn."""
    if not sys.stderr.isatty():
        yield lambda rec: None
        return
    try:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
    except ImportError:  # rich is optional: no bar, same output
        yield lambda rec: None
        return
    columns = (
        TextColumn("campaign"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=Console(stderr=True)) as bar:
        task = bar.add_task("runs", total=total, failed=0)
        failed = 0

        def done(rec: dict[str, Any]) -> None:
            nonlocal failed
            failed += not rec["success"]
            bar.update(task, advance=1, failed=failed)

        yield done


def run(args: argparse.Namespace) -> int:
    from ipd.lab import campaign

    _check(args)
    try:
        if args.out == DEFAULT_OUT:
            os.makedirs(os.path.dirname(DEFAULT_OUT), exist_ok=True)
        os.makedirs(output_folder(args.out), exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {args.out}: {exc.strerror or exc}") from None
    runs_path = os.path.join(args.out, "runs.jsonl")
    if args.counter is None:
        from ipd.core.profile import ANDROS

        args.counter = ANDROS.counter
    scenarios = [
        campaign.draw_scenario(
            args.seed,
            i,
            args.slip_rate,
            args.controller,
            args.counter,
            args.world,
            not args.ideal_surface,
            tuple(args.steps),
        )
        for i in range(args.runs)
    ]
    summary_path = os.path.join(args.out, "summary.json")
    t0 = time.monotonic()
    finished: list[dict[str, Any]] = []  # what completed, for the summary of an interrupted campaign
    interrupted: str | None = None  # the signal that stopped the campaign
    # The executor first: a campaign that cannot start (no scheduler) leaves the last one's files as
    # they were. Once it runs, the old summary goes with the runs.jsonl it summed up.
    with _executor(args.executor, args.workers, args.connect_timeout) as pool, _progress(args.runs) as bar:
        try:
            out = open(runs_path, "w", encoding="utf-8")  # noqa: SIM115 - closed below, written as runs finish
            if os.path.exists(summary_path):
                os.unlink(summary_path)
        except OSError as exc:
            raise UsageError(f"--out {args.out}: {exc.strerror or exc}") from None

        def on_done(rec: dict[str, Any]) -> None:
            finished.append(rec)
            bar(rec)

        with out, _stopped_by_sigterm():
            try:
                records = campaign.run_campaign(scenarios, pool, out, on_done)
            except KeyboardInterrupt as exc:
                interrupted = "SIGTERM" if isinstance(exc, _Terminated) else "SIGINT"
                records = sorted(finished, key=lambda r: r["run"])
    wall = time.monotonic() - t0
    config = {
        "seed": args.seed,
        "runs": args.runs,
        "slip_rate": args.slip_rate,
        "controller": args.controller,
        "counter": args.counter,
        "world": args.world,
        "surface": "ideal" if args.ideal_surface else "drawn",
        "executor": args.executor,
        "workers": args.workers if args.executor == "local" else None,
        "ranges": {
            "rise_in": campaign.RISE_IN,
            "run_in": campaign.RUN_IN,
            "steps": tuple(args.steps),
            "heading_deg": (0.0, 360.0),
            "start_heading_off_deg": campaign.START_HEADING_OFF_DEG,
            "start_offset_in": campaign.START_OFFSET_IN,
            "yaw_slip_deg": campaign.YAW_SLIP_DEG,
            "back_slip_steps": campaign.BACK_SLIP_STEPS,
            **(
                {
                    "overhang_in": campaign.OVERHANG_IN,
                    "rounded_nosing_rate": campaign.ROUNDED_NOSING_RATE,
                    "nosing_radius_in": campaign.NOSING_RADIUS_IN,
                    **(
                        {"friction": campaign.FRICTION}
                        if args.world == "physics"
                        else {"texture_rms_in": campaign.TEXTURE_RMS_IN}
                    ),
                }
                if not args.ideal_surface
                else {}
            ),
        },
    }
    summary = campaign.summarize(records, config)
    summary["wall_time_s"] = round(wall, 2)
    if interrupted:
        summary["interrupted"] = {"finished": len(records), "of": args.runs, "by": interrupted}
    with open(summary_path, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    if interrupted:
        print(
            f"interrupted: {len(records)} of {args.runs} runs finished ({interrupted}); "
            f"their summary is in {summary_path}",
            file=sys.stderr,
        )
        return 143 if interrupted == "SIGTERM" else 130
    print(
        f"{summary['runs']} runs, {summary['successes']} successes ({100 * summary['success_rate']:.1f} %), "
        f"{len(summary['failure_classes'])} failure classes, {wall:.1f} s wall; {summary_path}"
    )
    return 0 if summary["successes"] == summary["runs"] else 1
