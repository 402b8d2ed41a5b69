"""The trace recorder: one JSON line per tick, flushed as it is written, rotated by size.

The schema is ``docs/trace_format.md`` (version 2). A tick line holds what replay needs to re-execute
the tick (time, raw sensor frame, the datagrams received since the last tick) and what it compares
(state, tree statuses, outputs). A tree's structure is written once, in a ``tree`` line, when the
behaviour starts; tick lines carry only its statuses (one character a node) and the feedback and
values that changed (``TreeView`` folds them back into full rows for ``ipd dot`` and ``ipd plot``).
A crash loses at most the line being written: every line is flushed to the OS before the tick ends.
Files rotate like ``logging.handlers.RotatingFileHandler`` (``trace`` is the newest part, ``trace.1``
the one before, ...); every part starts with its own header line, then the running tree again.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import re
from collections.abc import Callable, Iterator
from dataclasses import fields
from pathlib import Path
from typing import IO, Any

from ipd.core.frames import ActuatorCommand, SensorFrame
from ipd.trees import TREES_REVISION

TRACE_VERSION = 2
DEFAULT_MAX_BYTES = 64 * 1024 * 1024
DEFAULT_BACKUPS = 20

_FRAME_FIELDS = tuple(f.name for f in fields(SensorFrame))
_AGE_FIELDS = frozenset(name for name in _FRAME_FIELDS if name.endswith("_age_s"))


_BINARY = re.compile(rb"[\x00-\x08\x0b\x0c\x0e-\x1f]")  # control bytes no JSON line holds


class TraceError(ValueError):
    """A trace that cannot be read: names the file and line."""


def _age(value: float) -> float | None:
    return None if value == math.inf else value


def frame_to_json(frame: SensorFrame) -> dict[str, Any]:
    """A SensorFrame as JSON values, exact: an infinite age (never seen) is written as null.

    Field by field, no reflection: it runs every tick (a test checks it names every field)."""
    f = frame
    return {
        "t": f.t,
        "ir_front_adc": f.ir_front_adc,
        "ir_rear_adc": f.ir_rear_adc,
        "ir_front_in": f.ir_front_in,
        "ir_rear_in": f.ir_rear_in,
        "dwt_front_v": f.dwt_front_v,
        "dwt_rear_v": f.dwt_rear_v,
        "track_front_deg": f.track_front_deg,
        "track_rear_deg": f.track_rear_deg,
        "heading_deg": f.heading_deg,
        "pitch_deg": f.pitch_deg,
        "roll_deg": f.roll_deg,
        "ir_age_s": _age(f.ir_age_s),
        "dwt_age_s": _age(f.dwt_age_s),
        "compass_age_s": _age(f.compass_age_s),
        "faults": list(f.faults),
    }


def frame_from_json(data: dict[str, Any]) -> SensorFrame:
    """The inverse of :func:`frame_to_json` (exact: JSON keeps every float's repr)."""
    kwargs: dict[str, Any] = {}
    for name in _FRAME_FIELDS:
        if name not in data:
            continue
        value = data[name]
        if name in _AGE_FIELDS and value is None:
            value = math.inf
        elif name == "faults":
            value = tuple(value)
        kwargs[name] = value
    return SensorFrame(**kwargs)


def command_to_json(command: ActuatorCommand) -> dict[str, float]:
    return {
        "linear_x_pct": command.linear_x_pct,
        "rotational_z_pct": command.rotational_z_pct,
        "front_track_pct": command.front_track_pct,
        "rear_track_pct": command.rear_track_pct,
    }


def command_from_json(data: dict[str, float]) -> ActuatorCommand:
    return ActuatorCommand(**data)


class TraceExists(FileExistsError):
    """A trace (or one of its rotated parts) is already at the path and overwriting was not asked for."""


class TraceWriter:
    """Writes the header and tick lines of a trace; rotates at ``max_bytes``.

    ``overwrite=False`` refuses a path where a trace or any of its parts already is (a second
    service must not wipe the trace a first one is writing); ``overwrite=True`` replaces it and
    removes its old rotated parts, which would otherwise be read as the new trace's head.
    ``deferred=True`` opens nothing until :meth:`open` (the service opens its trace only once its
    sockets are bound, so a failed start leaves no file).

    A write error (a full disk, a removed device) never raises: the 20 Hz tick and the robot's safe
    behaviour matter more than the record. Recording stops for good, the file is cut back to its
    last complete line (so it stays readable), ``error`` says why, ``lines_dropped`` counts every
    line not written since, and ``notify("recording_stopped", ...)`` is called once. Rotation that
    deletes the oldest part calls ``notify("part_deleted", ...)`` and the next part's header says
    which ticks are gone (``deleted``, docs/trace_format.md).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        header: dict[str, Any] | None = None,
        max_bytes: int = DEFAULT_MAX_BYTES,
        backups: int = DEFAULT_BACKUPS,
        fsync: bool = False,
        *,
        overwrite: bool = True,
        deferred: bool = False,
        notify: Callable[..., None] | None = None,
    ) -> None:
        self.path = Path(path)
        self.header = dict(header or {})
        self.max_bytes = max_bytes
        self.backups = backups
        self.fsync = fsync
        self.overwrite = overwrite
        self.notify = notify
        self.part = 0
        self.lines = 0
        self.error: str | None = None  # why recording stopped; None while recording
        self.lines_dropped = 0
        self.deleted: dict[str, int] | None = None  # the ticks rotation has deleted so far
        self.tree = TreeView()  # the running tree as written so far, repeated in each new part
        self._file: IO[bytes] | None = None
        self._size = 0  # bytes of whole lines in the current part
        self._first_ticks: dict[int, Any] = {}  # part -> its first tick, to say what a deletion lost
        if not deferred:
            self.open()

    @property
    def recording(self) -> bool:
        return self._file is not None and self.error is None

    def open(self) -> None:
        """Create the trace (no-op once open); raises :class:`TraceExists` or OSError."""
        if self._file is not None or self.error is not None:
            return
        parts = [p for p in trace_parts(self.path) if p.exists()]
        if parts and not self.overwrite:
            raise TraceExists(
                errno.EEXIST, "a trace is already there (give --overwrite to replace it)", str(parts[-1])
            )
        for old in parts:
            if old != self.path:
                old.unlink()
        self._file = self._open_part("wb" if self.overwrite else "xb")

    def _open_part(self, mode: str) -> IO[bytes]:
        f = open(self.path, mode, buffering=0)  # noqa: SIM115 - kept open for the run
        head = {"version": TRACE_VERSION, "kind": "header", "part": self.part}
        head |= {"trees_revision": TREES_REVISION, **self.header}
        if self.deleted is not None:
            head["deleted"] = dict(self.deleted)
        data = (json.dumps(head, separators=(",", ":")) + "\n").encode()
        self._size = 0
        self._file = f
        if not self._put(data):
            raise OSError(errno.EIO, self.error or "cannot write the header", str(self.path))
        return f

    def _put(self, data: bytes) -> bool:
        """Write whole lines with as many write(2) calls as it takes; on an error stop recording."""
        f = self._file
        if f is None or self.error is not None:
            return False
        try:
            view = memoryview(data)
            while view:
                view = view[f.write(view) or 0 :]
            if self.fsync:
                os.fsync(f.fileno())
        except OSError as exc:
            self._stop(exc)
            return False
        self._size += len(data)
        return True

    def _stop(self, exc: OSError) -> None:
        self.error = exc.strerror or str(exc)
        f, self._file = self._file, None
        if f is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(f.fileno(), self._size)  # drop a half-written line: the file stays readable
            with contextlib.suppress(OSError):
                f.close()
        if self.notify is not None:
            self.notify("recording_stopped", path=str(self.path), error=self.error, part=self.part)

    def write(self, line: dict[str, Any]) -> None:
        """Write one line (``version`` and ``kind`` are added when missing); never raises OSError.

        A tick line given with ``tree_nodes`` (a tree started on that tick) is written as a ``tree``
        line followed by the tick line without that key."""
        body = {"version": TRACE_VERSION, "kind": "tick", **line}
        tree_text = ""
        nodes = body.pop("tree_nodes", None)
        if nodes is not None:
            tree = {"version": TRACE_VERSION, "kind": "tree", "tick": body.get("tick"), "nodes": nodes}
            tree_text = json.dumps(tree, separators=(",", ":"), allow_nan=False) + "\n"
        text = json.dumps(body, separators=(",", ":"), allow_nan=False) + "\n"
        if not self.recording:
            self.lines_dropped += 1
            return
        if self.max_bytes and self._size + len(tree_text) + len(text) > self.max_bytes and self.lines:
            self._rotate(body.get("tick"), fresh_tree=nodes is not None)
            if not self.recording:
                self.lines_dropped += 1
                return
        if nodes is not None:
            self.tree.start(nodes)
        if body["kind"] == "tick":
            self.tree.tick(body)
            self._first_ticks.setdefault(self.part, body.get("tick"))
        if not self._put((tree_text + text).encode()):
            self.lines_dropped += 1
            return
        self.lines += 1

    def _rotate(self, tick: Any = None, fresh_tree: bool = False) -> None:
        assert self._file is not None
        self._file.close()
        self._file = None
        try:
            oldest = self.path.with_name(f"{self.path.name}.{self.backups}")
            if self.backups > 0 and oldest.exists():
                self._deleting(self.part - self.backups, tick)
            for i in range(self.backups - 1, 0, -1):
                older = self.path.with_name(f"{self.path.name}.{i}")
                if older.exists():
                    older.replace(self.path.with_name(f"{self.path.name}.{i + 1}"))
            if self.backups > 0:
                self.path.replace(self.path.with_name(f"{self.path.name}.1"))
            else:
                self._deleting(self.part, tick)
            self.part += 1
            self.lines = 0
            self._open_part("wb")
        except OSError as exc:
            if self.error is None:
                self._stop(exc)
            return
        if self.tree.nodes is not None and not fresh_tree:
            # A part read alone still knows the running tree: its structure and values so far.
            repeat = {"version": TRACE_VERSION, "kind": "tree", "tick": tick, "repeat": True}
            repeat |= {"nodes": self.tree.nodes, "values": self.tree.values_json()}
            self._put((json.dumps(repeat, separators=(",", ":"), allow_nan=False) + "\n").encode())

    def _deleting(self, part: int, next_tick: Any) -> None:
        """Rotation is about to delete ``part``: remember up to which tick the trace is gone."""
        following = self._first_ticks.get(part + 1, next_tick)
        self._first_ticks.pop(part, None)
        previous = self.deleted or {"parts": 0}
        self.deleted = {"parts": previous["parts"] + 1}
        if isinstance(following, int):
            self.deleted["before_tick"] = following
        if self.notify is not None:
            self.notify("part_deleted", path=str(self.path), part=part, **self.deleted)

    def close(self) -> None:
        if self._file is not None:
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


STATUS_NAME = {"S": "SUCCESS", "F": "FAILURE", "R": "RUNNING", "-": "INVALID"}
"""The status characters of a tick line's ``tree`` string (``ipd.trees.runner.STATUS_CHAR``)."""


class TreeView:
    """A trace's tree folded back into ``BehaviorRunner.snapshot()`` rows (docs/trace_format.md).

    ``start(nodes)`` on a ``tree`` line, ``tick(line)`` on every tick line in order; ``rows()`` is the
    tree as of the last tick: each node's static fields, its status from the tick's status string,
    and its feedback and values accumulated from the ``tree_changes`` of every tick since the start.
    """

    def __init__(self) -> None:
        self.nodes: list[list[Any]] | None = None
        self.values: list[dict[str, Any]] = []
        self.statuses: str | None = None

    def start(self, nodes: list[list[Any]], values: list[list[Any]] | None = None) -> None:
        self.nodes = nodes
        self.values = [{"feedback": ""} for _ in nodes]
        self.statuses = None
        for i, changed in values or ():
            self.values[i].update(changed)

    def tick(self, line: dict[str, Any]) -> None:
        self.statuses = line.get("tree")
        if self.statuses is None:  # no tree on this tick: the next one starts with its own tree line
            self.nodes = None
        if self.nodes is None:
            return
        for i, changed in line.get("tree_changes") or ():
            self.values[i].update(changed)

    def values_json(self) -> list[list[Any]]:
        return [[i, v] for i, v in enumerate(self.values) if v != {"feedback": ""}]

    def rows(self) -> list[dict[str, Any]]:
        """The tree of the last tick (``[]`` when no tree ran on it)."""
        nodes, statuses = self.nodes, self.statuses
        if nodes is None or not statuses or len(statuses) != len(nodes):
            return []
        rows = []
        for (i, name, kind, parent, stage), status, values in zip(nodes, statuses, self.values, strict=True):
            row = {"id": i, "name": name, "type": kind, "parent": parent, "status": STATUS_NAME.get(status)}
            row["feedback"] = values.get("feedback", "")
            if stage is not None:
                row["stage"] = stage
            row.update((k, v) for k, v in values.items() if k != "feedback")
            rows.append(row)
        return rows


def check_tree_line(where: str, line: dict[str, Any]) -> None:
    """Raise :class:`TraceError` unless ``line`` is a well-formed ``tree`` line."""
    nodes = line.get("nodes")
    if not isinstance(nodes, list) or not all(
        isinstance(n, list) and len(n) == 5 and n[0] == i for i, n in enumerate(nodes)
    ):
        raise TraceError(f"{where}: tree line without nodes [[id, name, type, parent, stage], ...]")
    if any(n[3] is not None and not (isinstance(n[3], int) and 0 <= n[3] < n[0]) for n in nodes):
        raise TraceError(f"{where}: tree line with a parent that is not an earlier node")
    values = line.get("values", [])
    if not isinstance(values, list) or not all(
        isinstance(v, list)
        and len(v) == 2
        and isinstance(v[0], int)
        and 0 <= v[0] < len(nodes)
        and isinstance(v[1], dict)
        for v in values
    ):
        raise TraceError(f"{where}: tree line values are not [[id, {{key: value}}], ...]")


def trace_parts(path: str | os.PathLike[str]) -> list[Path]:
    """The files of a trace, oldest first: ``path.N`` ... ``path.1``, ``path``."""
    base = Path(path)
    parts = []
    i = 1
    while base.with_name(f"{base.name}.{i}").exists():
        parts.append(base.with_name(f"{base.name}.{i}"))
        i += 1
    return [*reversed(parts), base]


def read_trace(
    path: str | os.PathLike[str],
    follow_rotation: bool = True,
    on_cut: Callable[[str], None] | None = None,
) -> Iterator[dict[str, Any]]:
    """Every line of a trace in order (headers included), as dicts.

    Raises :class:`TraceError` naming the file and line for anything that is not a trace line of a
    known version. The newest part's last line cut short (a crash, a full disk or SIGKILL in the
    middle of a write: it has no newline and is not JSON) is an error too unless ``on_cut`` is
    given: then it is dropped, ``on_cut`` is told what was dropped, and every complete line before
    it is kept. A cut line anywhere else is still an error.
    """
    files = trace_parts(path) if follow_rotation else [Path(path)]
    for index, file in enumerate(files):
        try:
            handle = open(file, "rb")  # noqa: SIM115
        except OSError as exc:
            raise TraceError(f"{file}: {exc.strerror or exc}") from None
        newest = index == len(files) - 1
        with handle:
            for number, raw in enumerate(handle, start=1):
                try:
                    if _BINARY.search(raw):  # JSON escapes every control character: not a trace
                        raise TraceError(f"{file}:{number}: not a text file")
                    line = json.loads(raw.decode("utf-8"))
                except TraceError:
                    raise
                except ValueError:  # UnicodeDecodeError is a ValueError
                    if newest and on_cut is not None and not raw.endswith(b"\n"):
                        on_cut(
                            f"{file}:{number}: dropped the last line, cut short at {len(raw)} bytes "
                            "(the writer was stopped mid-line: a crash, a full disk or a kill)"
                        )
                        return
                    what = "not a JSON line" if raw.endswith(b"\n") or not newest else "a cut last line"
                    raise TraceError(f"{file}:{number}: {what}") from None
                if not isinstance(line, dict) or line.get("version") != TRACE_VERSION:
                    older = isinstance(line, dict) and line.get("version") == 1
                    raise TraceError(
                        f"{file}:{number}: not a version {TRACE_VERSION} trace line"
                        + (" (a version 1 trace: record it again with this ipd)" if older else "")
                    )
                if number == 1 and line.get("kind") != "header":
                    raise TraceError(f"{file}:1: a trace part must start with a header line")
                yield line
