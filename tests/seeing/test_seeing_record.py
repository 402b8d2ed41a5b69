"""``ipd sim --record``: the service's trace format, every tick in order, through the Controller."""

from __future__ import annotations

import json

from seeing_helpers import ipd, lines_of

import jaus_codec as jc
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


def test_fractional_stairs_are_commanded_in_whole_inches_and_the_run_replays(tmp_path):
    """Set Behavior carries whole inches (thesis table 3-4): the controller is told 8 in and 11 in,
    the world keeps 7.5 in and 10.6 in, and the recorded run replays exactly."""
    out = tmp_path / "x.jsonl"
    plain = ipd("sim", "ascend", "--rise", "7.5", "--run", "10.6", "--steps", "3", "--heading", "0", "--json")
    done = ipd("sim", "ascend", "--rise", "7.5", "--run", "10.6", "--steps", "3", "--heading", "0",
               "--json", "--record", str(out))  # fmt: skip
    assert done.returncode == plain.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary.pop("trace") == str(out)
    assert summary == json.loads(plain.stdout)  # recording changes nothing
    assert summary["commanded"] == {"rise_in": 8.0, "run_in": 11.0, "steps": 3, "heading_deg": 0.0}
    lines = lines_of(out)
    assert lines[0]["stairs"] == {"rise_in": 7.5, "run_in": 10.6, "steps": 3}  # the world's true flight
    sent = [jc.decode(bytes.fromhex(i["hex"]))[1] for line in lines[1:] for i in line.get("inbound", ())]
    (behavior,) = [m for m in sent if isinstance(m, jc.SetBehavior)]
    assert (behavior.parameter_1, behavior.parameter_2, behavior.parameter_3) == (8, 11, 3)
    assert ipd("replay", str(out)).returncode == 0


def test_record_to_an_unwritable_file_is_one_line_and_exit_2(tmp_path):
    done = ipd("sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0",
               "--record", str(tmp_path / "no" / "such" / "dir.jsonl"))  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1
