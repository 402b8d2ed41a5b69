"""The trace recorder: versioned JSON lines, flushed per line, rotated by size, read back in order."""

from __future__ import annotations

import json
import math

import pytest

from ipd.frames import ActuatorCommand, SensorFrame
from ipd.trace import (
    TRACE_VERSION,
    TraceError,
    TraceWriter,
    command_from_json,
    command_to_json,
    frame_from_json,
    frame_to_json,
    read_trace,
    trace_parts,
)


def test_frame_and_command_round_trip_exactly():
    frame = SensorFrame(
        t=1.05,
        ir_front_adc=87,
        ir_rear_adc=None,
        ir_front_in=0.1 + 0.2,
        heading_deg=359.95,
        ir_age_s=0.0,
        dwt_age_s=math.inf,
        faults=("compass:closed",),
    )
    back = frame_from_json(json.loads(json.dumps(frame_to_json(frame))))
    assert back == frame
    cmd = ActuatorCommand(12.5, -3.25, 100.0, -100.0)
    assert command_from_json(json.loads(json.dumps(command_to_json(cmd)))) == cmd


def test_every_line_is_flushed_as_written(tmp_path):
    path = tmp_path / "t.jsonl"
    writer = TraceWriter(path, header={"profile": "andros"})
    for k in range(3):
        writer.write({"tick": k, "t": k * 0.05})
        # Readable by another process before close: nothing waits in a buffer.
        lines = path.read_text().splitlines()
        assert len(lines) == k + 2
        assert json.loads(lines[-1])["tick"] == k
    writer.close()
    lines = list(read_trace(path))
    assert lines[0]["kind"] == "header" and lines[0]["profile"] == "andros"
    assert all(line["version"] == TRACE_VERSION for line in lines)
    assert [line["tick"] for line in lines[1:]] == [0, 1, 2]


def test_rotation_keeps_every_line_in_order(tmp_path):
    path = tmp_path / "t.jsonl"
    with TraceWriter(path, header={"run": 1}, max_bytes=4096, backups=50) as writer:
        for k in range(400):
            writer.write({"tick": k, "pad": "x" * 40})
    parts = trace_parts(path)
    assert len(parts) > 3
    assert all(p.stat().st_size <= 4096 for p in parts)
    lines = list(read_trace(path))
    heads = [line for line in lines if line["kind"] == "header"]
    assert len(heads) == len(parts) and [h["part"] for h in heads] == list(range(len(parts)))
    assert [line["tick"] for line in lines if line["kind"] == "tick"] == list(range(400))


def test_non_finite_numbers_are_refused(tmp_path):
    with TraceWriter(tmp_path / "t.jsonl") as writer, pytest.raises(ValueError):
        writer.write({"x": math.nan})


@pytest.mark.parametrize(
    ("content", "where"),
    [
        ('{"version": 1, "kind": "header"}\n{"version": 1, "kind": "tick", "tick"\n', ":2:"),
        ('{"version": 9, "kind": "header"}\n', ":1:"),
        ('{"version": 1, "kind": "tick"}\n', ":1:"),
    ],
)
def test_bad_trace_names_the_line(tmp_path, content, where):
    path = tmp_path / "bad.jsonl"
    path.write_text(content)
    with pytest.raises(TraceError, match=where):
        list(read_trace(path))
