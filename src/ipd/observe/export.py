"""``ipd export TRACE -o climb.mcap``: a trace (docs/trace_format.md) as an MCAP file for Foxglove.

Each tick line becomes the messages of :class:`~ipd.observe.foxglove_channels.ChannelMapper` (the
channels the live server sends too), stamped with the tick's controller time, plus the trace's lines
verbatim on ``/ipd/trace``, so that ``ipd replay`` and ``ipd plot`` read the file back
(:func:`mcap_lines`) and replay stays exact.

The world's truth of a simulated run is not in the trace: it is re-simulated here, from the header
(stairs, heading, start, seed, sensor dropouts) and the recorded commands, through the same
:class:`~ipd.hardware.sim.SimulatedRobot` the run used, and each tick's re-simulated sensor frame is
checked against the recorded one. A run the header does not fully describe (``ipd sim --slip``, a start
offset) diverges; from the first tick it does, ``/ipd/truth`` stops and the report says where.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ipd.core.profile import PlatformProfile
from ipd.observe.foxglove_channels import CHANNELS, TRACE, ChannelMapper, encode, time_ns
from ipd.service.trace import TraceError, command_from_json, frame_to_json

MCAP_MAGIC = b"\x89MCAP0\r\n"  # the MCAP file's first 8 bytes (mcap.dev specification, "Magic")


def is_mcap(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` starts with the MCAP magic (False for an unreadable or short file)."""
    try:
        with open(path, "rb") as handle:
            return handle.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return False


# ------------------------------------------------------------------------------------ world's truth
class TruthReplay:
    """The simulated world of a recorded run, driven by the recorded commands, tick by tick."""

    def __init__(self, robot: Any) -> None:
        self.robot = robot
        self.diverged_at: int | None = None

    @classmethod
    def from_header(cls, header: dict[str, Any], profile: PlatformProfile) -> TruthReplay | None:
        """The world of a ``hardware: sim`` header; None for a real robot or a header without stairs."""
        from ipd.core.stair_geometry import StairParams
        from ipd.hardware.sim import SensorDropout, SimulatedRobot

        stairs = header.get("stairs")
        if header.get("hardware") != "sim" or not isinstance(stairs, dict):
            return None
        try:
            params = StairParams(
                float(stairs["rise_in"]),
                float(stairs["run_in"]),
                int(stairs["steps"]),
                float(header.get("stair_heading_deg", 0.0)),
            )
            direction = header.get("behaviour") or ("descend" if header.get("start") == "top" else "ascend")
            dropouts = []
            for spec in header.get("dropouts") or ():  # DEVICE@START+SECONDS, as ipd run --dropout takes
                device, rest = str(spec).split("@")
                start, duration = rest.split("+")
                dropouts.append(SensorDropout(device, float(start), float(duration)))  # type: ignore[arg-type]
            robot = SimulatedRobot(
                params, direction, profile, seed=int(header.get("seed", 0)), disturbances=tuple(dropouts)
            )
        except (KeyError, TypeError, ValueError):
            return None
        return cls(robot)

    def step(self, line: dict[str, Any]) -> Any:
        """The truth after this tick's read and write (as the live tap sees it), or None once the
        re-simulated frame differs from the recorded one."""
        if self.diverged_at is not None:
            return None
        t = float(line["t"])
        frame = self.robot.read(t)
        if frame_to_json(frame) != line.get("frame"):
            self.diverged_at = int(line["tick"])
            return None
        self.robot.write(command_from_json(line["command"]), t)
        return self.robot.truth


# ------------------------------------------------------------------------------------------ export
@dataclass
class ExportReport:
    trace: str
    output: str
    ticks: int
    messages: int
    bytes: int
    duration_s: float
    wall_s: float
    truth: str  # "none" (not simulated), "whole run", or "to tick K" (re-simulation diverged there)

    def as_json(self) -> dict[str, Any]:
        return {
            "trace": self.trace,
            "output": self.output,
            "ticks": self.ticks,
            "messages": self.messages,
            "bytes": self.bytes,
            "duration_s": round(self.duration_s, 3),
            "bytes_per_minute": round(self.bytes / self.duration_s * 60) if self.duration_s > 0 else None,
            "wall_s": round(self.wall_s, 3),
            "ticks_per_s": round(self.ticks / self.wall_s) if self.wall_s > 0 else None,
            "truth": self.truth,
        }


def _trace_lines(trace: Any) -> Iterator[tuple[float, dict[str, Any], dict[str, Any] | None]]:
    """(time, verbatim line, tick line or None) for the header, tree, tick and end lines in order."""
    t0 = trace.ticks[0].t
    yield t0, trace.header, None
    trees: dict[int, list[dict[str, Any]]] = {}
    for index, tree in trace.trees:
        trees.setdefault(index, []).append(tree)
    for index, item in enumerate(trace.ticks):
        for tree in trees.get(index, ()):
            yield item.t, tree, None
        line = {k: v for k, v in item.line.items() if k != "tree_nodes"}  # load_trace's addition
        yield item.t, line, line
    if trace.end is not None:
        yield float(trace.end.get("t", trace.ticks[-1].t)), trace.end, None


def export_mcap(
    trace_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    profile: PlatformProfile | None = None,
) -> ExportReport:
    """Write ``trace_path`` as MCAP to ``output``; :class:`TraceError` for a trace that cannot be read."""
    from mcap.writer import CompressionType, Writer

    from ipd.observe.replay import load_trace, profile_of

    start = time.perf_counter()
    trace = load_trace(trace_path)
    profile = profile or profile_of(trace.header)
    mapper = ChannelMapper(trace.header, profile)
    world = TruthReplay.from_header(trace.header, profile)
    count = 0
    with open(output, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library="ipd export")
        ids = {}
        for channel in CHANNELS:
            schema = writer.register_schema(channel.schema_name, "jsonschema", channel.schema_bytes)
            ids[channel.topic] = writer.register_channel(channel.topic, "json", schema)
        writer.add_metadata("ipd.trace_header", {k: str(v) for k, v in trace.header.items()})
        sequence = 0
        for t, verbatim, tick_line in _trace_lines(trace):
            ns = time_ns(t)
            writer.add_message(ids[TRACE.topic], ns, encode(verbatim), ns, sequence)
            sequence += 1
            count += 1
            if tick_line is None:
                if verbatim.get("kind") == "tree":
                    mapper.start_tree(verbatim["nodes"], verbatim.get("values"))
                continue
            truth = world.step(tick_line) if world is not None else None
            for channel, t_msg, message in mapper.tick(tick_line, truth):
                writer.add_message(ids[channel.topic], time_ns(t_msg), encode(message), ns, sequence)
                sequence += 1
                count += 1
        writer.finish()
    if world is None:
        truth_note = "none"
    elif world.diverged_at is None:
        truth_note = "whole run"
    else:
        truth_note = f"to tick {world.diverged_at}"
    return ExportReport(
        str(trace_path),
        str(output),
        len(trace.ticks),
        count,
        Path(output).stat().st_size,
        trace.duration_s,
        time.perf_counter() - start,
        truth_note,
    )


# ---------------------------------------------------------------------------------------- reading back
def mcap_lines(path: str | os.PathLike[str]) -> Iterator[tuple[str, dict[str, Any]]]:
    """The trace lines an exported MCAP file carries on ``/ipd/trace``, in order, each with its
    ``file:message`` for error messages: what :func:`ipd.observe.replay.load_trace` reads."""
    import json

    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            found = [
                (message.sequence, message.data)
                for _, _, message in reader.iter_messages(topics=[TRACE.topic], log_time_order=False)
            ]
    except OSError as exc:
        raise TraceError(f"{path}: {exc.strerror or exc}") from None
    except (McapError, ValueError, EOFError) as exc:
        raise TraceError(f"{path}: not a readable MCAP file ({exc})") from None
    if not found:
        raise TraceError(f"{path}: an MCAP file without {TRACE.topic} (not written by ipd export)")
    found.sort(key=lambda item: item[0])
    for number, (_, data) in enumerate(found, 1):
        where = f"{path}:{TRACE.topic}[{number}]"
        try:
            line = json.loads(data)
        except ValueError:
            raise TraceError(f"{where}: not a JSON trace line") from None
        if not isinstance(line, dict):
            raise TraceError(f"{where}: not a JSON object")
        yield where, line
