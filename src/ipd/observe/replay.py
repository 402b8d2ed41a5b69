"""Replay (``ipd replay``): re-execute a recorded run through the same
:class:`~ipd.service.controller.Controller`.

A trace (``docs/trace_format.md``) holds, per tick, the inputs (time, raw sensor frame, the datagrams
received since the last tick) and what the controller made of them (state, tree status, command,
replies). The Controller is pure, so feeding the inputs back on the recorded clock must give the
recorded outputs, tick for tick: every tick's command, replies and whole record (state, stage, tree
structure, statuses and changed feedback and values, percepts, counters, events) are compared, and
the first tick that differs is reported with what differs. A trace's ``tree`` line (the structure of
a tree started on a tick) is compared as that tick's ``tree_nodes``.

Raw sensor logs that ``ipd`` did not record (CSV or JSON lines of time, IR ADC counts, DWT volts,
heading; ``docs/replay.md``) are replayed with the behaviour and stairs given on the command line:
there is nothing to compare, the result is a summary (and optionally a trace of the re-execution).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ipd.core.calibration import dwt_angle_deg, gp2d12_distance_in
from ipd.core.frames import NEVER, SensorFrame
from ipd.core.profile import ANDROS, PROFILES, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.hardware.logged import LoggedSensors
from ipd.service.access import AllowList
from ipd.service.closed_loop import ClosedLoopTick, run_closed_loop
from ipd.service.controller import Controller, Inbound
from ipd.service.discovery import DiscoveryConfig
from ipd.service.tick_record import outputs, tick_line
from ipd.service.trace import (
    TraceError,
    TraceWriter,
    TreeView,
    check_tree_line,
    frame_from_json,
    read_trace,
    trace_parts,
)
from ipd.trees import TREES_REVISION
from jaus_codec import Address

MAX_DIFFERENCES = 8  # what differs on the first differing tick, at most this many items
_TICK_KEYS = ("tick", "t", "frame", "inbound", "command")
_NOT_COMPARED = frozenset({"version", "kind", "tick", "t", "frame", "inbound", "inbound_dropped"})  # inputs


# ------------------------------------------------------------------------------------- reading a trace
@dataclass
class TraceTick:
    """One tick line of a trace and where it is (for error messages and reports)."""

    where: str  # "file:line"
    line: dict[str, Any]
    frame: SensorFrame
    inbox: list[Inbound]

    @property
    def tick(self) -> int:
        return int(self.line["tick"])

    @property
    def t(self) -> float:
        return float(self.line["t"])


@dataclass
class Trace:
    path: str
    header: dict[str, Any]
    ticks: list[TraceTick]
    end: dict[str, Any] | None = None
    trees: list[tuple[int, dict[str, Any]]] = field(default_factory=list)  # (tick index, tree line)
    dropped: list[str] = field(default_factory=list)  # what reading left out (a cut last line), to tell

    @property
    def duration_s(self) -> float:
        return self.ticks[-1].t - self.ticks[0].t if self.ticks else 0.0

    def tree_rows(self, tick: TraceTick | int) -> list[dict[str, Any]]:
        """The tree at ``tick`` (a TraceTick or an index into ``ticks``) as ``BehaviorRunner.snapshot()``
        rows: the last tree line's structure, the tick's statuses, the feedback and values folded
        from the tree's first tick up to this one (``[]`` when no tree ran on that tick)."""
        index = tick if isinstance(tick, int) else tick.tick - self.ticks[0].tick
        start = max((i for i, _ in self.trees if i <= index), default=None)
        if start is None:
            return []
        view = TreeView()
        tree = next(line for i, line in reversed(self.trees) if i == start)
        view.start(tree["nodes"], tree.get("values"))
        for item in self.ticks[start : index + 1]:
            view.tick(item.line)
        return view.rows()

    def each_tree_rows(self) -> Iterator[list[dict[str, Any]]]:
        """``tree_rows`` of every tick in order, in one pass."""
        view = TreeView()
        starts = dict(self.trees)  # a later line for the same tick (a repeat) wins
        for i, item in enumerate(self.ticks):
            if i in starts:
                view.start(starts[i]["nodes"], starts[i].get("values"))
            view.tick(item.line)
            yield view.rows()


def _numbered(
    path: str | os.PathLike[str], on_cut: Callable[[str], None] | None = None
) -> Iterator[tuple[str, dict[str, Any]]]:
    """``read_trace`` with each line's ``file:line`` (every part starts with its header line)."""
    parts = trace_parts(path)
    index, number = -1, 0
    for line in read_trace(path, on_cut=on_cut):
        if line.get("kind") == "header":
            index, number = index + 1, 0
        number += 1
        yield f"{parts[min(index, len(parts) - 1)]}:{number}", line


def _check_number(where: str, name: str, value: Any, allow_none: bool = True) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TraceError(f"{where}: {name} is {value!r}, not a number")


def _tick_inputs(where: str, line: dict[str, Any]) -> tuple[SensorFrame, list[Inbound]]:
    missing = [k for k in _TICK_KEYS if k not in line]
    if missing:
        raise TraceError(f"{where}: tick line without {', '.join(missing)}")
    _check_number(where, "t", line["t"], allow_none=False)
    raw = line["frame"]
    if not isinstance(raw, dict):
        raise TraceError(f"{where}: frame is not an object")
    for name, value in raw.items():
        if name == "faults":
            if not isinstance(value, list) or not all(isinstance(f, str) for f in value):
                raise TraceError(f"{where}: frame.faults is not a list of names")
        else:
            _check_number(where, f"frame.{name}", value)
    try:
        frame = frame_from_json(raw)
    except TypeError as exc:
        raise TraceError(f"{where}: frame: {exc}") from None
    inbox = []
    if not isinstance(line["inbound"], list):
        raise TraceError(f"{where}: inbound is not a list")
    for i, item in enumerate(line["inbound"]):
        try:
            inbox.append(
                Inbound(float(item["t"]), bytes.fromhex(item["hex"]), str(item["peer"]), str(item["framing"]))
            )
        except (KeyError, TypeError, ValueError):
            raise TraceError(
                f"{where}: inbound[{i}] is not a recorded datagram (t, peer, framing, hex)"
            ) from None
    return frame, inbox


def load_trace(path: str | os.PathLike[str]) -> Trace:
    """Every tick of a trace, checked; :class:`TraceError` names the file and line of the first bad one.

    An MCAP file written by ``ipd export`` is read from the trace lines it carries verbatim
    (``ipd.observe.export.mcap_lines``), so it replays and plots as the trace it came from. A last
    line cut short (a crash, a full disk, SIGKILL) is left out and said in ``Trace.dropped``."""
    from ipd.observe.export import is_mcap, mcap_lines

    dropped: list[str] = []
    lines = mcap_lines(path) if is_mcap(path) else _numbered(path, dropped.append)
    header: dict[str, Any] | None = None
    ticks: list[TraceTick] = []
    trees: list[tuple[int, dict[str, Any]]] = []
    tree: tuple[str, dict[str, Any]] | None = None  # a tree line waiting for its tick
    end = None
    for where, line in lines:
        kind = line.get("kind")
        if kind == "header":
            header = header or line
            continue
        if kind == "end":
            end = line
            continue
        if kind == "tree":
            check_tree_line(where, line)
            tree = (where, line)
            continue
        if kind != "tick":
            continue  # a later version may add kinds of line; this one replays ticks
        if end is not None:
            raise TraceError(f"{where}: a tick after the end line")
        frame, inbox = _tick_inputs(where, line)
        if ticks and line["tick"] != ticks[-1].tick + 1:
            raise TraceError(
                f"{where}: tick {line['tick']} follows tick {ticks[-1].tick} (a gap in the trace)"
            )
        if tree is not None:
            tree_where, tree_line = tree
            if tree_line.get("tick") != line["tick"]:
                raise TraceError(
                    f"{tree_where}: tree line for tick {tree_line.get('tick')} before tick {line['tick']}"
                )
            trees.append((len(ticks), tree_line))
            if not tree_line.get("repeat"):  # the tree started on this tick: replay compares it
                line["tree_nodes"] = tree_line["nodes"]
            tree = None
        ticks.append(TraceTick(where, line, frame, inbox))
    if header is None:
        raise TraceError(f"{path}: empty trace")
    if not ticks:
        raise TraceError(f"{path}: no tick lines")
    if tree is not None:
        dropped.append(f"{tree[0]}: dropped a tree line whose tick was not written")
    return Trace(str(path), header, ticks, end, trees, dropped)


def profile_of(header: dict[str, Any]) -> PlatformProfile:
    name = header.get("profile", ANDROS.name)
    if name not in PROFILES:
        raise TraceError(f"trace header names profile {name!r}; known: {', '.join(PROFILES)}")
    return PROFILES[name]


def controller_for(header: dict[str, Any]) -> Controller:
    """The Controller the recording ran, rebuilt from the trace header."""
    try:
        address = Address(*(int(x) for x in str(header.get("address", "1.1.99.1")).split(".")))
    except (TypeError, ValueError):
        raise TraceError(f"trace header address {header.get('address')!r} is not S.N.C.I") from None
    try:  # traces recorded before discovery have neither key: the controller then sends nothing unasked
        discovery = DiscoveryConfig.from_json(header["discovery"]) if "discovery" in header else None
        allow = AllowList.parse(header["allow"]) if "allow" in header else None
    except (TypeError, ValueError, AttributeError) as exc:
        raise TraceError(f"trace header discovery/allow: {exc}") from None
    return Controller(
        profile_of(header),
        address,
        halt_controller=str(header.get("controller", "predictive")),
        authority=int(header.get("authority", 0)),
        discovery=discovery,
        allow=allow,
        status_outcome=bool(header.get("status_outcome", False)),  # absent: recorded before it
    )


# ---------------------------------------------------------------------------------------- comparing
def _plain(value: Any) -> Any:
    """JSON's view of a value (tuples become lists, non-finite floats null), as the trace holds it."""
    return json.loads(json.dumps(value, default=str))


def _diff(path: str, recorded: Any, replayed: Any, out: list[dict[str, Any]]) -> None:
    if len(out) >= MAX_DIFFERENCES or recorded == replayed:
        return
    if isinstance(recorded, dict) and isinstance(replayed, dict):
        for key in sorted(set(recorded) | set(replayed), key=str):
            _diff(f"{path}.{key}", recorded.get(key), replayed.get(key), out)
        return
    if isinstance(recorded, list) and isinstance(replayed, list) and len(recorded) == len(replayed):
        for i, (a, b) in enumerate(zip(recorded, replayed, strict=True)):
            _diff(f"{path}[{i}]", a, b, out)
        return
    out.append({"what": path, "recorded": recorded, "replayed": replayed})


def differences(recorded: dict[str, Any], replayed: dict[str, Any]) -> list[dict[str, Any]]:
    """What differs between a recorded tick line and its re-execution (a key either side lacks too)."""
    out: list[dict[str, Any]] = []
    for key, value in recorded.items():
        if key in _NOT_COMPARED:
            continue
        mine = replayed.get(key)
        if value == mine:
            continue
        mine = _plain(mine)
        if value != mine:
            _diff(key, value, mine, out)
    for key in replayed.keys() - recorded.keys():
        if key not in _NOT_COMPARED:
            _diff(key, None, _plain(replayed[key]), out)
    return out


@dataclass
class ReplayReport:
    trace: str
    ticks: int
    t_start: float
    t_end: float
    compared: bool
    wall_s: float
    first_difference: dict[str, Any] | None = None
    final_state: str | None = None
    last_result: dict[str, Any] | None = None
    recorded_revision: int = TREES_REVISION  # the trees' revision that recorded the trace

    @property
    def identical(self) -> bool:
        return self.first_difference is None

    @property
    def speed_x(self) -> float:
        span = self.t_end - self.t_start + (1.0 / 20.0 if self.ticks else 0.0)
        return span / self.wall_s if self.wall_s > 0 else math.inf

    def as_json(self) -> dict[str, Any]:
        return {
            "trace": self.trace,
            "ticks": self.ticks,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "compared": self.compared,
            "identical": self.identical if self.compared else None,
            "first_difference": self.first_difference,
            "final_state": self.final_state,
            "last_result": self.last_result,
            "recorded_trees_revision": self.recorded_revision,
            "trees_revision": TREES_REVISION,
            "wall_s": round(self.wall_s, 4),
            "speed_x": round(self.speed_x, 1),
        }


def replay_trace(
    trace: Trace,
    *,
    until: float | None = None,
    compare: bool = True,
    progress: Callable[[int], None] | None = None,
) -> ReplayReport:
    """Feed every tick's inputs (up to ``until`` seconds) back through a fresh Controller; with
    ``compare``, stop at the first tick whose outputs differ from the recording."""
    controller = controller_for(trace.header)
    first: dict[str, Any] | None = None
    done = 0
    t_start = trace.ticks[0].t
    t_end = t_start
    start = time.perf_counter()
    for item in trace.ticks:
        if until is not None and item.t > until:
            break
        result = controller.step(item.t, item.frame, item.inbox)
        done += 1
        t_end = item.t
        if progress is not None:
            progress(1)
        if compare:
            found = differences(item.line, outputs(result))
            if found:
                first = {"tick": item.tick, "t": item.t, "where": item.where, "differences": found}
                break
    wall = time.perf_counter() - start
    return ReplayReport(
        trace.path,
        done,
        t_start,
        t_end,
        compare,
        wall,
        first,
        controller.state,
        controller.last_result,
        recorded_revision(trace.header),
    )


def recorded_revision(header: dict[str, Any]) -> int:
    """The trees' revision a trace was recorded by (``ipd.trees.TREES_REVISION``; 1 before it was kept)."""
    value = header.get("trees_revision", 1)
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise TraceError(f"trace header trees_revision {value!r} is not a revision number")
    return value


@dataclass
class Conversion:
    """What :func:`convert_trace` wrote: the ticks, and the first whose command changed."""

    source: str
    output: str
    ticks: int
    from_revision: int
    first_command_change: dict[str, Any] | None

    def as_json(self) -> dict[str, Any]:
        return {
            "trace": self.source,
            "output": self.output,
            "ticks": self.ticks,
            "from_trees_revision": self.from_revision,
            "trees_revision": TREES_REVISION,
            "first_command_change": self.first_command_change,
        }


def convert_trace(trace: Trace, output: str | os.PathLike[str], *, overwrite: bool = False) -> Conversion:
    """The documented converter for a trace recorded by earlier trees: re-execute its recorded
    inputs (every frame and datagram, unchanged) through today's Controller and write them with
    today's outputs, so the new trace replays exactly. The trees may decide differently from some
    tick on; from then the recorded frames are what the old decisions made the world give, so the
    new trace is an open-loop re-execution, not a new run. The first tick whose command differs is
    returned (and named in the new header, ``converted_from``)."""
    source = recorded_revision(trace.header)
    header = {k: v for k, v in trace.header.items() if k not in ("version", "kind", "part", "deleted")}
    header |= {"trees_revision": TREES_REVISION, "status_outcome": True}  # today's outputs, all of them
    controller = controller_for(header)
    header["converted_from"] = {"trace": str(trace.path), "trees_revision": source}
    changed: dict[str, Any] | None = None
    lines: list[dict[str, Any]] = []
    for item in trace.ticks:
        result = controller.step(item.t, item.frame, item.inbox)
        line = tick_line(item.tick, item.t, item.frame, item.inbox, result)
        if changed is None and _plain(line["command"]) != item.line.get("command"):
            changed = {
                "tick": item.tick,
                "t": item.t,
                "where": item.where,
                "recorded": item.line.get("command"),
                "converted": _plain(line["command"]),
            }
        lines.append(line)
    header["converted_from"]["first_command_change"] = None if changed is None else changed["tick"]
    with TraceWriter(output, header, max_bytes=0, overwrite=overwrite) as writer:
        for line in lines:
            writer.write(line)
        if writer.error is not None:
            raise OSError(f"{output}: {writer.error}")
    return Conversion(str(trace.path), str(output), len(lines), source, changed)


# -------------------------------------------------------------------------------------- raw sensor logs
RAW_COLUMNS = ("t", "ir_front_adc", "ir_rear_adc", "dwt_front_v", "dwt_rear_v", "heading_deg")
RAW_OPTIONAL = ("pitch_deg", "roll_deg")
# The TCM2's measuring ranges (thesis 2.3.3): heading 0..360 deg (either sign taken), pitch +-90, roll +-180.
RAW_TILT_MAX = (90.0, 180.0)


def sniff(path: str | os.PathLike[str]) -> str:
    """The kind of file: "trace" (or an MCAP file of one), "jsonl" (a raw log as JSON lines) or "csv",
    from its first line."""
    from ipd.observe.export import is_mcap

    if is_mcap(path):
        return "trace"
    try:
        with open(path, encoding="utf-8") as handle:
            for text in handle:
                text = text.strip()
                if not text:
                    continue
                if text.startswith("{"):
                    try:
                        first = json.loads(text)
                    except ValueError:
                        raise TraceError(f"{path}:1: not a JSON line") from None
                    is_trace = (
                        isinstance(first, dict) and first.get("kind") == "header" and "version" in first
                    )
                    return "trace" if is_trace else "jsonl"
                return "csv"
    except OSError as exc:
        raise TraceError(f"{path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise TraceError(f"{path}: not a text file") from None
    raise TraceError(f"{path}: empty file")


def _raw_rows(path: Path, kind: str) -> Iterator[tuple[int, dict[str, Any]]]:
    text = path.read_text(encoding="utf-8-sig")
    if kind == "jsonl":
        for number, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except ValueError:
                raise TraceError(f"{path}:{number}: not a JSON line") from None
            if not isinstance(row, dict):
                raise TraceError(f"{path}:{number}: not a JSON object")
            yield number, row
        return
    lines = [
        (n, s)
        for n, s in enumerate(text.splitlines(), start=1)
        if s.strip() and not s.lstrip().startswith("#")
    ]
    if not lines:
        raise TraceError(f"{path}: no rows")
    head_no, head = lines[0]
    names = [c.strip() for c in next(csv.reader(io.StringIO(head)))]
    missing = [c for c in RAW_COLUMNS if c not in names]
    if missing:
        raise TraceError(f"{path}:{head_no}: header row lacks column(s) {', '.join(missing)}")
    for number, line in lines[1:]:
        cells = next(csv.reader(io.StringIO(line)))
        if len(cells) != len(names):
            raise TraceError(f"{path}:{number}: {len(cells)} cells, the header has {len(names)}")
        yield number, {k: (v.strip() or None) for k, v in zip(names, cells, strict=True)}


def _value(path: Path, number: int, row: dict[str, Any], name: str, kind: type) -> Any:
    value = row.get(name)
    if value is None:
        return None
    try:
        if isinstance(value, bool):
            raise ValueError
        number_value = float(value)
        if not math.isfinite(number_value):
            raise ValueError
    except (TypeError, ValueError):
        raise TraceError(f"{path}:{number}: {name} is {value!r}, not a number") from None
    if kind is int:
        if number_value != int(number_value) or not 0 <= number_value <= 255:
            raise TraceError(f"{path}:{number}: {name} {value!r} is not an ADC count 0..255")
        return int(number_value)
    return number_value


def load_raw_log(path: str | os.PathLike[str], profile: PlatformProfile = ANDROS) -> list[SensorFrame]:
    """A raw sensor log as SensorFrames (``docs/replay.md``): one row a tick; an empty cell (CSV) or a
    null or missing key (JSON lines) means no new sample of that device on that row."""
    path = Path(path)
    kind = sniff(path)
    if kind == "trace":
        raise TraceError(f"{path}: this is an ipd trace; replay it without --behavior")
    frames: list[SensorFrame] = []
    last = {"ir": None, "dwt": None, "compass": None}
    values: dict[str, Any] = {}
    for number, row in _raw_rows(path, kind):
        t = _value(path, number, row, "t", float)
        if t is None:
            raise TraceError(f"{path}:{number}: no time t")
        if frames and t <= frames[-1].t:
            raise TraceError(f"{path}:{number}: t {t:g} does not increase")
        fa, ra = (_value(path, number, row, n, int) for n in ("ir_front_adc", "ir_rear_adc"))
        fv, rv = (_value(path, number, row, n, float) for n in ("dwt_front_v", "dwt_rear_v"))
        heading = _value(path, number, row, "heading_deg", float)
        pitch, roll = (_value(path, number, row, n, float) for n in RAW_OPTIONAL)
        for name, value, limit in (
            ("heading_deg", heading, 360.0),
            *zip(RAW_OPTIONAL, (pitch, roll), RAW_TILT_MAX, strict=True),
        ):
            if value is not None and abs(value) > limit:
                raise TraceError(
                    f"{path}:{number}: {name} {value:g} is out of range -{limit:g}..{limit:g} deg"
                )
        if fa is not None and ra is not None:
            last["ir"] = t
            values |= {
                "ir_front_adc": fa,
                "ir_rear_adc": ra,
                "ir_front_in": gp2d12_distance_in(fa, profile.gp2d12),
                "ir_rear_in": gp2d12_distance_in(ra, profile.gp2d12),
            }
        if fv is not None and rv is not None:
            last["dwt"] = t
            values |= {
                "dwt_front_v": fv,
                "dwt_rear_v": rv,
                "track_front_deg": dwt_angle_deg(fv, profile.dwt_front),
                "track_rear_deg": dwt_angle_deg(rv, profile.dwt_rear),
            }
        if heading is not None:
            last["compass"] = t
            values |= {"heading_deg": heading % 360.0, "pitch_deg": pitch, "roll_deg": roll}
        ages = {f"{k}_age_s": (NEVER if v is None else t - v) for k, v in last.items()}
        frames.append(SensorFrame(t=t, **values, **ages))
    if not frames:
        raise TraceError(f"{path}: no rows")
    return frames


@dataclass
class RawReplay:
    log: str
    ticks: int
    t_end: float
    final_state: str
    last_result: dict[str, Any] | None
    steps_counted: int | None
    stages: list[dict[str, Any]] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {
            "log": self.log,
            "ticks": self.ticks,
            "t_end": self.t_end,
            "final_state": self.final_state,
            "result": (self.last_result or {}).get("result"),
            "last_result": self.last_result,
            "steps_counted": self.steps_counted,
            "stages": self.stages,
            "refused": self.refused,
        }


def replay_raw(
    frames: list[SensorFrame],
    direction: str,
    params: StairParams,
    *,
    log: str = "",
    profile: PlatformProfile = ANDROS,
    controller: str = "predictive",
    until: float | None = None,
    record: str | os.PathLike[str] | None = None,
    progress: Callable[[int], None] | None = None,
) -> RawReplay:
    """Run the Controller over logged frames with ``direction`` commanded on ``params``: the closed
    loop of ``ipd sim`` (``ipd.service.closed_loop``) on the log's own clock, ending when the
    behaviour does or the log (or ``until``) runs out; optionally write the re-execution as a trace."""
    hardware = LoggedSensors(frames)
    ticks = sum(1 for f in frames if until is None or f.t <= until)
    stages: list[dict[str, Any]] = []
    refused: list[str] = []
    last: dict[str, Any] = {}

    def watch(tick: ClosedLoopTick) -> None:
        for event in tick.result.record.get("events", ()):
            if event["event"] == "stage":
                stages.append({"t": tick.t, "stage": event.get("stage"), "name": event.get("name")})
            elif event["event"] == "refused":
                refused.append(f"{event.get('message')}: {event.get('reason')}")
        last.update(t=tick.t, state=tick.controller.state, result=tick.controller.last_result)
        if progress is not None:
            progress(1)

    summary, _ = run_closed_loop(
        hardware,
        params,
        direction,
        profile=profile,
        controller=controller,
        clock=hardware.t_of,
        max_time_s=math.inf,
        max_ticks=ticks,
        settle_s=0.0,
        trace=record,
        header={"hardware": "log", "source": str(log), "virtual_time": False},
        on_tick=watch,
    )
    return RawReplay(
        str(log),
        summary["ticks"],
        last.get("t", 0.0),
        last.get("state", "Initialize"),
        last.get("result"),
        summary["steps_counted"],
        stages,
        refused,
    )
