"""``ipd stairs TRACE [--json] [--counter estimator|rules] [--stairs RISE,RUN,STEPS]``: run the stair
counter over a logged IR trace (issue 3, issue 12).

TRACE is a CSV with a header holding at least ``t`` (s), ``front_adc``, ``rear_adc`` (raw counts),
one row per 20 Hz sample; other columns are ignored (a trace has no drive hint and no pitch).
``--descend`` arms end of world (the landing edge counts as step 1). ``--counter estimator`` runs
the stair-position estimator, which needs the flight: ``--stairs RISE,RUN,STEPS`` (inches, as Set
Behavior gives them); without it the rules count (a one-line note on stderr says so when
``--counter estimator`` was asked for; the profile's default counter falls back silently).
``--on-flight``: the trace starts on the flight, its place within a step unknown (the count is
then relative to the start). A bad file or argument: one line naming the problem, exit 2.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys

from ipd.cli import UsageError
from ipd.core.frames import SensorFrame
from ipd.core.perception import Perception
from ipd.core.profile import PROFILES
from ipd.core.stair_geometry import StairParams

REQUIRED = ("t", "front_adc", "rear_adc")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trace", metavar="TRACE", help="CSV with columns t, front_adc, rear_adc")
    parser.add_argument("--json", action="store_true", help="print one JSON summary as the last line")
    parser.add_argument("--descend", action="store_true", help="descent: arm end of world")
    parser.add_argument("--profile", default="andros", choices=sorted(PROFILES))
    parser.add_argument(
        "--counter", choices=("estimator", "rules"), default=None,
        help="the stair-position estimator (needs --stairs) or issue 3's rules (default: the profile's)",
    )  # fmt: skip
    parser.add_argument("--stairs", metavar="RISE,RUN,STEPS", default=None, help="the flight, inches")
    parser.add_argument("--on-flight", action="store_true", help="the trace starts on the flight")


def parse_stairs(text: str) -> StairParams:
    """``RISE,RUN,STEPS`` -> StairParams; anything else is a usage error."""
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        rise, run, steps = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UsageError(
            f"--stairs {text!r}: expected RISE,RUN,STEPS (inches, inches, a whole number)"
        ) from None
    if not (math.isfinite(rise) and math.isfinite(run) and rise > 0 and run > 0 and 1 <= steps <= 200):
        raise UsageError(f"--stairs {text!r}: rise and run must be positive, steps 1..200")
    return StairParams(rise, run, steps)


def _text(path: str) -> str:
    """The file as text; a byte that is not UTF-8 is named by its row (line) number."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise UsageError(f"{path}: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        row = data.count(b"\n", 0, exc.start) + 1
        raise UsageError(f"{path}: row {row}: byte 0x{data[exc.start]:02x} is not UTF-8 text") from None


def read_trace(path: str) -> list[tuple[float, int, int]]:
    rows: list[tuple[float, int, int]] = []
    reader = csv.reader(io.StringIO(_text(path), newline=""))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise UsageError(f"{path}: empty file (no header row)") from None
    except csv.Error as exc:
        raise UsageError(f"{path}: row 1: {exc}") from None
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise UsageError(f"{path}: row 1: header lacks column(s) {', '.join(missing)}")
    idx = [header.index(c) for c in REQUIRED]
    last_t = -math.inf
    try:
        for row in reader:
            row_no = reader.line_num
            if not row:
                continue
            try:
                t, f, r = (row[i].strip() for i in idx)
            except IndexError:
                raise UsageError(f"{path}: row {row_no}: too few columns") from None
            try:
                tv, fv, rv = float(t), float(f), float(r)
            except ValueError:
                raise UsageError(f"{path}: row {row_no}: not a number in t/front_adc/rear_adc") from None
            if not math.isfinite(tv) or tv < last_t:
                raise UsageError(f"{path}: row {row_no}: t must be finite and non-decreasing")
            if not all(math.isfinite(v) and v == int(v) and 0 <= v <= 255 for v in (fv, rv)):
                raise UsageError(f"{path}: row {row_no}: ADC counts must be integers 0..255")
            last_t = tv
            rows.append((tv, int(fv), int(rv)))
    except csv.Error as exc:
        raise UsageError(f"{path}: row {reader.line_num}: {exc}") from None
    if not rows:
        raise UsageError(f"{path}: no data rows")
    return rows


def run(args: argparse.Namespace) -> int:
    stairs = parse_stairs(args.stairs) if args.stairs is not None else None
    rows = read_trace(args.trace)
    perception = Perception(PROFILES[args.profile], args.counter)
    perception.reset(
        "descend" if args.descend else "ascend", stairs, "on_flight" if args.on_flight else "approach"
    )
    if perception.fallback and args.counter == "estimator":  # asked for, not the profile's default
        print(f"ipd stairs: counting by the rules: {perception.fallback} (give --stairs)", file=sys.stderr)
    events = []
    eow_t = None
    for t, f, r in rows:
        p = perception.update(SensorFrame(t, ir_front_adc=f, ir_rear_adc=r, ir_age_s=0.0))
        if p.end_of_world and eow_t is None:
            eow_t = t
        if p.step_event:
            events.append({"t": t, "delta": p.step_event, "count": p.step_count})
            if not args.json:
                print(f"t={t:.3f}s  {p.step_event:+d}  count={p.step_count}")
    count = events[-1]["count"] if events else 0
    if args.json:
        summary = {"count": count, "events": events, "end_of_world": eow_t, "samples": len(rows)}
        summary["counter"] = perception.counter_used
        print(json.dumps(summary, allow_nan=False))
    else:
        print(f"count={count} samples={len(rows)} end_of_world={eow_t}")
    return 0
