"""The trace recorder: one JSON line per tick, flushed as it is written, rotated by size.

The schema is ``docs/trace_format.md``. A line holds what replay needs to re-execute the tick (time,
raw sensor frame, the datagrams received since the last tick) and what it compares (state, tree
status, outputs). A crash loses at most the line being written: every line is flushed to the OS
before the tick ends. Files rotate like ``logging.handlers.RotatingFileHandler`` (``trace`` is the
newest part, ``trace.1`` the one before, ...), and every part starts with its own header line.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from dataclasses import fields
from pathlib import Path
from typing import IO, Any

from ipd.frames import ActuatorCommand, SensorFrame

TRACE_VERSION = 1
DEFAULT_MAX_BYTES = 64 * 1024 * 1024
DEFAULT_BACKUPS = 20

_FRAME_FIELDS = tuple(f.name for f in fields(SensorFrame))
_AGE_FIELDS = frozenset(name for name in _FRAME_FIELDS if name.endswith("_age_s"))


class TraceError(ValueError):
    """A trace that cannot be read: names the file and line."""


def frame_to_json(frame: SensorFrame) -> dict[str, Any]:
    """A SensorFrame as JSON values: an infinite age (never seen) is written as null."""
    out: dict[str, Any] = {}
    for name in _FRAME_FIELDS:
        value = getattr(frame, name)
        if name in _AGE_FIELDS and math.isinf(value):
            value = None
        elif name == "faults":
            value = list(value)
        out[name] = value
    return out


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


class TraceWriter:
    """Writes the header and tick lines of a trace; rotates at ``max_bytes``."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        header: dict[str, Any] | None = None,
        max_bytes: int = DEFAULT_MAX_BYTES,
        backups: int = DEFAULT_BACKUPS,
        fsync: bool = False,
    ) -> None:
        self.path = Path(path)
        self.header = dict(header or {})
        self.max_bytes = max_bytes
        self.backups = backups
        self.fsync = fsync
        self.part = 0
        self.lines = 0
        self._file: IO[str] = self._open()

    def _open(self) -> IO[str]:
        f = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 - kept open for the run
        head = {"version": TRACE_VERSION, "kind": "header", "part": self.part, **self.header}
        f.write(json.dumps(head, separators=(",", ":")) + "\n")
        f.flush()
        return f

    def write(self, line: dict[str, Any]) -> None:
        """Write one line (``version`` and ``kind`` are added when missing) and flush it."""
        body = {"version": TRACE_VERSION, "kind": "tick", **line}
        text = json.dumps(body, separators=(",", ":"), allow_nan=False) + "\n"
        if self.max_bytes and self._file.tell() + len(text) > self.max_bytes and self.lines:
            self._rotate()
        self._file.write(text)
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())
        self.lines += 1

    def _rotate(self) -> None:
        self._file.close()
        for i in range(self.backups - 1, 0, -1):
            older = self.path.with_name(f"{self.path.name}.{i}")
            if older.exists():
                older.replace(self.path.with_name(f"{self.path.name}.{i + 1}"))
        if self.backups > 0:
            self.path.replace(self.path.with_name(f"{self.path.name}.1"))
        self.part += 1
        self.lines = 0
        self._file = self._open()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def trace_parts(path: str | os.PathLike[str]) -> list[Path]:
    """The files of a trace, oldest first: ``path.N`` ... ``path.1``, ``path``."""
    base = Path(path)
    parts = []
    i = 1
    while base.with_name(f"{base.name}.{i}").exists():
        parts.append(base.with_name(f"{base.name}.{i}"))
        i += 1
    return [*reversed(parts), base]


def read_trace(path: str | os.PathLike[str], follow_rotation: bool = True) -> Iterator[dict[str, Any]]:
    """Every line of a trace in order (headers included), as dicts.

    Raises :class:`TraceError` naming the file and line for anything that is not a trace line of a
    known version. A last line cut short by a crash is reported too (the caller decides).
    """
    files = trace_parts(path) if follow_rotation else [Path(path)]
    for file in files:
        try:
            handle = open(file, encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            raise TraceError(f"{file}: {exc.strerror or exc}") from None
        with handle:
            for number, text in enumerate(handle, start=1):
                try:
                    line = json.loads(text)
                except ValueError:
                    raise TraceError(f"{file}:{number}: not a JSON line") from None
                if not isinstance(line, dict) or line.get("version") != TRACE_VERSION:
                    raise TraceError(f"{file}:{number}: not a version {TRACE_VERSION} trace line")
                if number == 1 and line.get("kind") != "header":
                    raise TraceError(f"{file}:1: a trace part must start with a header line")
                yield line
