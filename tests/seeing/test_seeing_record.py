"""``ipd sim --record``: the service's trace format, every tick in order, through the Controller."""

from __future__ import annotations

from seeing_helpers import ipd, lines_of

from ipd.service.trace import TRACE_VERSION


def test_recorded_sim_trace_is_a_service_trace(ascent_trace):
    lines = lines_of(ascent_trace)
    header, end = lines[0], lines[-1]
    ticks = [line for line in lines[1:-1] if line["kind"] != "tree"]  # a tree line per behaviour
    assert header["kind"] == "header" and header["version"] == TRACE_VERSION
    assert [line["kind"] for line in lines].count("tree") == 1
    assert {"profile", "tick_s", "address", "controller"} <= set(header)
    assert end["kind"] == "end" and end["reason"] == "complete" and end["ticks"] == len(ticks)
    assert [t["tick"] for t in ticks] == list(range(len(ticks)))
    assert all(t["kind"] == "tick" for t in ticks)
    # The scripted OCU: control at t = 0, Set Behavior once Ready, both accepted.
    accepted = [e["message"] for t in ticks for e in t["events"] if e["event"] == "accepted"]
    assert accepted == ["RequestComponentControl", "SetBehavior"]
    assert ticks[-1]["last_result"]["result"] == "SUCCESS"


def test_record_refuses_stairs_set_behavior_cannot_carry(tmp_path):
    out = tmp_path / "x.jsonl"
    done = ipd("sim", "ascend", "--rise", "7.5", "--run", "11", "--steps", "3", "--heading", "0",
               "--record", str(out))  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "whole inches" in done.stderr
    done = ipd("sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0",
               "--record", str(tmp_path / "no" / "such" / "dir.jsonl"))  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1
