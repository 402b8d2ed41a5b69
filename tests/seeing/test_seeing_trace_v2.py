"""Trace version 2: the tree's structure once per behaviour, per tick its statuses and what changed;
folded back, a trace tick gives the very rows ``BehaviorRunner.snapshot()`` gave on that tick."""

from __future__ import annotations

import math

import pytest
from seeing_helpers import lines_of

from ipd.core.stair_geometry import StairParams
from ipd.observe.replay import load_trace, replay_trace
from ipd.service.controller import Controller
from ipd.service.recording import run_recorded
from ipd.service.trace import TRACE_VERSION


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A short simulated ascent recorded in-process, with the runner's own snapshot of every tick."""
    path = tmp_path_factory.mktemp("v2") / "ascent.jsonl"
    snapshots: dict[int, list[dict]] = {}  # tick index -> the running tree's snapshot
    original = Controller._record
    ticks = iter(range(1_000_000))

    def spy(self, percepts):
        record = original(self, percepts)
        index = next(ticks)
        if self.running is not None:
            snapshots[index] = self.running.runner.snapshot()
        return record

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Controller, "_record", spy)
        summary = run_recorded("ascend", StairParams(7, 11, 3, 90.0), path, seed=3)
    assert summary["result"] == "SUCCESS"
    return path, snapshots


def _same_value(recorded, live):
    if isinstance(live, float):
        return recorded == pytest.approx(live, abs=1e-4) if math.isfinite(live) else recorded is None
    return recorded == live


def test_folded_trace_rows_are_the_runners_snapshots(recorded):
    path, snapshots = recorded
    trace = load_trace(path)
    assert len(snapshots) > 100
    for index, rows in trace_rows_by_index(trace, snapshots):
        live = snapshots[index]
        assert [r["id"] for r in rows] == [r["id"] for r in live]
        for got, want in zip(rows, live, strict=True):
            assert got.keys() == want.keys(), (index, got, want)
            assert all(_same_value(got[k], want[k]) for k in want), (index, got, want)


def trace_rows_by_index(trace, snapshots):
    all_rows = list(trace.each_tree_rows())
    for index in snapshots:
        assert trace.tree_rows(index) == all_rows[index]  # random access and one pass agree
        yield index, all_rows[index]


def test_structure_once_statuses_as_a_string_and_only_changes(recorded):
    path, _ = recorded
    lines = lines_of(path)
    assert all(line["version"] == TRACE_VERSION == 2 for line in lines)
    trees = [line for line in lines if line["kind"] == "tree"]
    assert len(trees) == 1  # one behaviour: its structure once
    nodes = trees[0]["nodes"]
    ticks = [line for line in lines if line["kind"] == "tick"]
    after = lines[lines.index(trees[0]) + 1]
    assert after["kind"] == "tick" and after["tick"] == trees[0]["tick"]  # the tick it started on
    with_tree = [t for t in ticks if t["tree"]]
    assert with_tree
    assert all(len(t["tree"]) == len(nodes) and set(t["tree"]) <= set("SFR-") for t in with_tree)
    # Most ticks change a handful of nodes, never re-send all of them.
    changed = [len(t["tree_changes"]) for t in with_tree[1:]]
    assert max(changed) < len(nodes) and sorted(changed)[len(changed) // 2] <= 5


def test_the_completion_tick_shows_the_finished_tree(recorded):
    path, _ = recorded
    trace = load_trace(path)
    events = [[e["event"] for e in t.line["events"]] for t in trace.ticks]
    (done,) = [i for i, kinds in enumerate(events) if "complete" in kinds]
    line = trace.ticks[done].line
    assert line["behaviour"] is None and line["tree"][0] == "S"  # the root succeeded, as recorded
    rows = trace.tree_rows(done)
    assert rows[0]["status"] == "SUCCESS" and rows[0]["parent"] is None
    assert trace.ticks[done + 1].line["tree"] is None and trace.tree_rows(done + 1) == []


def test_a_wrong_status_or_change_is_a_difference(recorded, tmp_path):
    from seeing_helpers import write_lines

    path, _ = recorded
    lines = lines_of(path)
    i = next(k for k, line in enumerate(lines) if line["kind"] == "tick" and line["tree_changes"] and k > 100)
    lines[i]["tree"] = lines[i]["tree"].replace("R", "S", 1)
    lines[i]["tree_changes"] = lines[i]["tree_changes"][1:]
    edited = tmp_path / "edited.jsonl"
    write_lines(edited, lines)
    report = replay_trace(load_trace(edited))
    assert report.first_difference["tick"] == lines[i]["tick"]
    what = {d["what"].split("[")[0] for d in report.first_difference["differences"]}
    assert what == {"tree", "tree_changes"}


def test_an_edited_tree_line_is_a_difference_at_its_tick(recorded, tmp_path):
    from seeing_helpers import write_lines

    path, _ = recorded
    lines = lines_of(path)
    i = next(k for k, line in enumerate(lines) if line["kind"] == "tree")
    lines[i]["nodes"][1][1] = "Renamed"
    edited = tmp_path / "edited.jsonl"
    write_lines(edited, lines)
    report = replay_trace(load_trace(edited))
    assert report.first_difference["tick"] == lines[i]["tick"]
    assert report.first_difference["differences"][0]["what"] == "tree_nodes[1][1]"
