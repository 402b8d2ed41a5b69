"""Every number and output path a user gives ``ipd``, checked once, in one place per kind.

The argparse ``type=`` functions below turn a string into a value or refuse it with one line (the
parser prints ``ipd VERB: argument --x: ...`` and exits 2, see ``ipd.cli.main``): no NaN, no
infinity, nothing out of the range the value means something in, an integer where the value is
carried as one. Each range says why it is what it is.

Output files follow one rule (:func:`output_file`, README "Output files"): the format is ``--format``
or else the file's suffix; without ``--format`` an unknown or missing suffix is an error; the parent
folder must exist (nothing is created on the way); the file is written at exactly the path given (no
suffix added).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ipd.cli import UsageError

ArgError = argparse.ArgumentTypeError

# JAUS carries component, node, subsystem IDs and authority codes as one unsigned byte (RA 3.3).
BYTE = (0, 255)
# A seed is any non-negative integer numpy and random accept; bounded to 64 bits so it fits a
# trace header and a campaign line as an exact JSON integer everywhere.
SEED_MAX = 2**64 - 1
TRACE_FORMATS = ("jsonl",)  # ipd run/sim/replay --record: JSON lines, docs/trace_format.md


def _number(text: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ArgError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise ArgError(f"{text!r} is not a finite number")
    return value


def real(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """A finite float in [lo, hi] (``lo_open``: lo itself excluded)."""

    def parse(text: str) -> float:
        value = _number(text)
        low_bad = lo is not None and (value <= lo if lo_open else value < lo)
        if low_bad or (hi is not None and value > hi):
            raise ArgError(f"{text} is out of range: {_range_text(lo, hi, lo_open)}{unit}")
        return value

    parse.__name__ = "number"
    return parse


def integer(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """A whole number in [lo, hi] (written as digits: ``1e3`` and ``2.0`` are refused)."""

    def parse(text: str) -> int:
        try:
            value = int(text.strip())
        except (TypeError, ValueError):
            raise ArgError(f"{text!r} is not a whole number") from None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ArgError(f"{value} is out of range: {_range_text(lo, hi, False)}")
        return value

    parse.__name__ = "integer"
    return parse


def _range_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    def g(x: float) -> str:
        return str(x) if isinstance(x, int) else f"{x:g}"

    if lo is not None and hi is not None:
        return f"more than {g(lo)} and at most {g(hi)}" if lo_open else f"{g(lo)}..{g(hi)}"
    if lo is not None:
        return f"{'more than' if lo_open else 'at least'} {g(lo)}"
    return f"at most {g(hi)}" if hi is not None else "any"


# The kinds of number ipd takes, each one place.
positive = real(0.0, lo_open=True)  # a length, a speed factor, a rate
non_negative = real(0.0)
duration_s = real(0.0, lo_open=True, unit=" s")  # a time span, seconds
time_s = real(0.0, unit=" s")  # a point on a trace's or simulation's clock (it starts at 0)
heading_deg = real(-360.0, 360.0, unit=" deg")  # a compass heading, either way round (taken mod 360)
flipper_deg = real(-180.0, 180.0, unit=" deg")  # a track (flipper) angle: one turn either way
percent = real(-100.0, 100.0, unit=" %")  # a JAUS wrench effort, -100..100 % (RA 3.3 Set Wrench Effort)
probability = real(0.0, 1.0)
byte = integer(*BYTE)
seed = integer(0, SEED_MAX)
count = integer(1)  # how many of something: runs, workers, reports
tick = integer(0)
dpi = integer(1, 2400)  # dots per inch of a picture: 2400 is beyond any printer's resolution
# What a JAUS message carries, as ``ipd send`` puts it on the wire: the service, not the client,
# decides what makes sense (and says why it refuses), so these are the wire's own ranges.
behavior = integer(1, 8)  # Set/Query Behavior X = 1..8 (thesis table 3-4)
uint32 = integer(0, 2**32 - 1)  # Set Behavior parameters 1-4: unsigned int (thesis table 3-4)
float32 = real(-3.4028234663852886e38, 3.4028234663852886e38)  # parameters 5-8: float32
# Create Service Connection's rate: a scaled unsigned short, 0..1092 Hz (OpenJAUS).
report_rate_hz = real(0.0, 1092.0, lo_open=True, unit=" Hz")


def port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ArgError(f"port {text!r} is not a number") from None
    if not 0 <= value <= 65535:
        raise ArgError(f"port {value} is out of range 0..65535")
    return value


def host_port(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (IPv6 as ``[::1]:PORT``)."""
    from ipd.service.hostport import parse_host_port

    try:
        return parse_host_port(text)
    except ValueError as exc:
        raise ArgError(str(exc)) from None


def stair_params(rise: float, run: float, steps: float, heading: float, *, whole_inches: bool = False) -> Any:
    """The one check of a staircase a user gives (``--stairs``, ``ipd sim --rise/--run/--steps``):
    ``StairParams.checked`` (ipd.core.stair_geometry), as a usage error."""
    from ipd.core.stair_geometry import InvalidStairs, StairParams

    try:
        return StairParams.checked(rise, run, steps, heading, whole_inches=whole_inches)
    except InvalidStairs as exc:
        raise UsageError(str(exc)) from None


def _stairs(text: str, whole_inches: bool) -> Any:
    parts = text.split(",")
    if len(parts) != 4:
        raise ArgError(f"wants RISE,RUN,STEPS,HEADING, got {text!r}")
    try:
        values = []
        for name, part, parse in zip(("rise", "run", "steps", "heading"), parts, _STAIR_PARTS, strict=True):
            try:
                values.append(parse(part))
            except ArgError as exc:
                raise ArgError(f"{name} {exc}") from None
        return stair_params(*values, whole_inches=whole_inches)
    except (ArgError, UsageError) as exc:
        raise ArgError(f"{text!r}: {exc}") from None


_STAIR_PARTS = (_number, _number, integer(), _number)


def stairs(text: str) -> Any:
    """``RISE,RUN,STEPS,HEADING`` (in, in, count, deg), the form every verb's ``--stairs`` takes."""
    return _stairs(text, whole_inches=False)


def whole_inch_stairs(text: str) -> Any:
    """``--stairs`` where it becomes a Set Behavior: rise and run in whole inches (thesis table 3-4)."""
    return _stairs(text, whole_inches=True)


# Where the simulated robot starts: the front axle up to 20 ft (240 in) from riser 1 or the landing
# edge, the length of a hall or a landing; the simulator needs the robot off the flight (>= 0).
start_offset_in = real(0.0, 240.0, unit=" in")


def slip(spec: str) -> str:
    """``ipd sim --slip``: ``yaw:STEP:DEG``, ``back:STEP:STEPS`` or ``KIND@T:AMOUNT``, checked by its
    own parser (``ipd.hardware.sim.noise.parse_disturbance``, which the campaign's run lines use too)
    and kept as the spec."""
    from ipd.hardware.sim.noise import parse_disturbance

    try:
        parse_disturbance(spec)
    except ValueError as exc:
        raise ArgError(str(exc)) from None
    return spec


def dropout(spec: str) -> tuple[str, Any]:
    """``DEVICE@START+SECONDS`` (``ipd run --dropout``) -> (the spec, a SensorDropout)."""
    from ipd.hardware.sim import SensorDropout

    try:
        device, rest = spec.split("@")
        start, duration = rest.split("+")
    except ValueError:
        raise ArgError(f"wants DEVICE@START+SECONDS (ir, dwt, compass), got {spec!r}") from None
    if device not in ("ir", "dwt", "compass"):
        raise ArgError(f"{spec!r}: the device is ir, dwt or compass")
    try:
        return spec, SensorDropout(device, time_s(start), duration_s(duration))  # type: ignore[arg-type]
    except ArgError as exc:
        raise ArgError(f"{spec!r}: {exc}") from None


# ------------------------------------------------------------------------------------- output paths
def output_file(
    path: str, formats: Sequence[str], fmt: str | None = None, flag: str = "-o"
) -> tuple[Path, str]:
    """The one rule for a file ipd writes: (the path, exactly as given; its format)."""
    p = Path(path)
    suffix = p.suffix.lower().lstrip(".")
    known = ", ".join(f".{f}" for f in formats)
    if fmt is None:
        if not suffix:
            raise UsageError(f"{flag} {path}: no suffix to tell the format; name it {known}")
        if suffix not in formats:
            raise UsageError(f"{flag} {path}: unknown suffix .{suffix} (this writes {known})")
        fmt = suffix
    _parent_exists(p, flag, path)
    if p.is_dir():
        raise UsageError(f"{flag} {path}: is a folder")
    return p, fmt


def output_folder(path: str, flag: str = "--out") -> Path:
    """A folder ipd writes into: its parent must exist; it is created if missing."""
    p = Path(path)
    _parent_exists(p, flag, path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{flag} {path}: exists and is not a folder")
    return p


def _parent_exists(p: Path, flag: str, path: str) -> None:
    parent = p.parent
    if not parent.is_dir():
        what = f"{parent} is not a folder" if parent.exists() else f"the folder {parent} does not exist"
        raise UsageError(f"{flag} {path}: {what}")
