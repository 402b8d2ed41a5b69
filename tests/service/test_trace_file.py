"""The trace recorder: versioned JSON lines, flushed per line, rotated by size, read back in order."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from ipd.core.frames import ActuatorCommand, SensorFrame
from ipd.service.trace import (
    TRACE_VERSION,
    TraceError,
    TraceWriter,
    TreeView,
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
    # Written field by field (no reflection on the tick): every field of SensorFrame is there.
    assert list(frame_to_json(frame)) == [f.name for f in dataclasses.fields(SensorFrame)]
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
        ('{"version": 2, "kind": "header"}\n{"version": 2, "kind": "tick", "tick"\n', ":2:"),
        ('{"version": 9, "kind": "header"}\n', ":1:"),
        ('{"version": 2, "kind": "tick"}\n', ":1:"),
        ('{"version": 1, "kind": "header"}\n', ":1: .*version 1 trace"),
    ],
)
def test_bad_trace_names_the_line(tmp_path, content, where):
    path = tmp_path / "bad.jsonl"
    path.write_text(content)
    with pytest.raises(TraceError, match=where):
        list(read_trace(path))


NODES = [[0, "root", "Sequence", None, None], [1, "a", "Drive", 0, None], [2, "b", "Stage", 0, 3]]


def _tree_ticks(writer: TraceWriter, n: int) -> None:
    """A tree started on tick 0 whose node 1 changes every tick."""
    for k in range(n):
        changes = [[1, {"travelled_in": k / 10, "feedback": f"{k} in"}]]
        line = {"tick": k, "tree": "RR-", "tree_changes": changes}
        if k == 0:
            line["tree_nodes"] = NODES
        writer.write(line)


def test_a_tree_is_written_once_in_its_own_line(tmp_path):
    path = tmp_path / "t.jsonl"
    with TraceWriter(path) as writer:
        _tree_ticks(writer, 3)
        writer.write({"tick": 3, "tree": None, "tree_changes": []})
    lines = list(read_trace(path))
    assert [line["kind"] for line in lines] == ["header", "tree", "tick", "tick", "tick", "tick"]
    assert lines[1]["nodes"] == NODES and lines[1]["tick"] == 0
    assert all("tree_nodes" not in line for line in lines)
    view = TreeView()
    view.start(lines[1]["nodes"])
    for line in lines[2:5]:
        view.tick(line)
    rows = view.rows()
    assert [r["status"] for r in rows] == ["RUNNING", "RUNNING", "INVALID"]
    assert rows[1] == {
        "id": 1, "name": "a", "type": "Drive", "parent": 0, "status": "RUNNING",
        "feedback": "2 in", "travelled_in": 0.2,
    }  # fmt: skip
    assert rows[2]["stage"] == 3 and rows[2]["feedback"] == ""
    view.tick(lines[5])
    assert view.rows() == []


def test_each_rotated_part_starts_with_the_running_tree(tmp_path):

    path = tmp_path / "t.jsonl"
    with TraceWriter(path, header={"profile": "andros"}, max_bytes=2048, backups=50) as writer:
        _tree_ticks(writer, 60)
    parts = trace_parts(path)
    assert len(parts) > 2
    for part in parts[1:]:
        head, tree, tick = list(read_trace(part, follow_rotation=False))[:3]
        assert head["kind"] == "header" and tree["kind"] == "tree" and tree["repeat"] is True
        assert tree["tick"] == tick["tick"] and tree["nodes"] == NODES
        # A part read alone still folds back to the whole tree: values so far come with the repeat.
        view = TreeView()
        view.start(tree["nodes"], tree["values"])
        view.tick(tick)
        assert view.rows()[1]["travelled_in"] == tick["tick"] / 10
    lines = [line for line in read_trace(path) if line["kind"] == "tick"]
    assert [line["tick"] for line in lines] == list(range(60))
