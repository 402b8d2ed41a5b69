"""``ipd replay``: a recorded simulated run re-executes exactly; an edited, cut or corrupt trace is caught."""

from __future__ import annotations

import json
import re

import pytest
from seeing_helpers import ipd, lines_of, write_lines

from ipd.observe.replay import load_trace, replay_trace
from ipd.service.trace import TraceError


@pytest.mark.parametrize("which", ["ascent_trace", "descent_trace"])
def test_recorded_sim_run_replays_exactly(which, request):
    path = request.getfixturevalue(which)
    trace = load_trace(path)
    report = replay_trace(trace)
    assert report.identical and report.ticks == len(trace.ticks)
    assert report.last_result is not None and report.last_result["result"] == "SUCCESS"
    done = ipd("replay", str(path), "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["identical"] is True and out["ticks"] == len(trace.ticks)
    assert done.stderr == ""  # no progress bar in --json / pipe output


def _climbing_tick(lines: list[dict]) -> int:
    """Index of a tick line in the middle of the flight (a behaviour running, steps being counted)."""
    running = [i for i, line in enumerate(lines) if line.get("kind") == "tick" and line.get("behaviour")]
    return running[len(running) // 2]


def test_one_edited_sensor_value_is_reported_at_its_tick(ascent_trace, tmp_path):
    lines = lines_of(ascent_trace)
    i = _climbing_tick(lines)
    frame = lines[i]["frame"]
    frame["ir_front_adc"] = (frame["ir_front_adc"] + 60) % 256
    frame["ir_front_in"] = None  # as a raw log would have it: perception converts the counts
    edited = tmp_path / "edited.jsonl"
    write_lines(edited, lines)
    done = ipd("replay", str(edited))
    assert done.returncode == 1
    first = done.stdout.splitlines()[0]
    assert first.startswith(f"tick {lines[i]['tick']} ")
    assert f"edited.jsonl:{i + 1}" in first
    assert "percepts.ir_front_in" in done.stdout
    js = json.loads(ipd("replay", str(edited), "--json").stdout)
    assert js["identical"] is False and js["first_difference"]["tick"] == lines[i]["tick"]


def test_an_edited_output_is_reported_too(ascent_trace, tmp_path):
    lines = lines_of(ascent_trace)
    i = _climbing_tick(lines)
    lines[i]["command"]["linear_x_pct"] += 1.0
    edited = tmp_path / "edited.jsonl"
    write_lines(edited, lines)
    report = replay_trace(load_trace(edited))
    assert report.first_difference["tick"] == lines[i]["tick"]
    assert [d["what"] for d in report.first_difference["differences"]] == ["command.linear_x_pct"]


def test_a_cut_last_line_is_dropped_and_said_and_the_rest_replays(ascent_trace, tmp_path):
    """A crash, a full disk or SIGKILL mid-write cuts the last line: every complete tick replays."""
    lines = ascent_trace.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[:40]) + lines[40][: len(lines[40]) // 2])
    done = ipd("replay", str(cut), "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["identical"] is True
    ticks = sum('"kind":"tick"' in line for line in lines[:40])
    assert json.loads(done.stdout)["ticks"] == ticks
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "cut.jsonl:41: dropped the last line" in done.stderr


def test_a_cut_line_in_the_middle_is_an_error_naming_its_line(ascent_trace, tmp_path):
    lines = ascent_trace.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[:40]) + lines[40][: len(lines[40]) // 2] + "\n" + "".join(lines[41:]))
    done = ipd("replay", str(cut))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "cut.jsonl:41: not a JSON line" in done.stderr


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda line: line["frame"].__setitem__("heading_deg", "north"), "frame.heading_deg"),
        (lambda line: line.pop("frame"), "without frame"),
        (lambda line: line["inbound"].append({"t": 0, "hex": "zz"}), "inbound[0]"),
        (lambda line: line.__setitem__("tick", line["tick"] + 5), "a gap"),
    ],
)
def test_corrupt_tick_line_names_its_line(ascent_trace, tmp_path, edit, message):
    lines = lines_of(ascent_trace)
    edit(lines[10])
    bad = tmp_path / "bad.jsonl"
    write_lines(bad, lines)
    with pytest.raises(TraceError, match=f"bad.jsonl:11: .*{re.escape(message)}"):
        load_trace(bad)
    done = ipd("replay", str(bad))
    assert done.returncode == 2 and "bad.jsonl:11" in done.stderr and done.stderr.count("\n") == 1


def test_missing_and_garbage_files_are_usage_errors(tmp_path):
    done = ipd("replay", str(tmp_path / "nope.jsonl"))
    assert done.returncode == 2 and "nope.jsonl" in done.stderr
    garbage = tmp_path / "garbage.bin"
    garbage.write_bytes(b"\xff\xfe\x00garbage")
    done = ipd("replay", str(garbage))
    assert done.returncode == 2 and done.stderr.count("\n") == 1


def test_until_stops_early_and_no_compare_only_reexecutes(ascent_trace):
    out = json.loads(ipd("replay", str(ascent_trace), "--until", "2.0", "--json").stdout)
    assert out["t_end"] <= 2.0 and out["ticks"] == 41 and out["identical"] is True
    out = json.loads(ipd("replay", str(ascent_trace), "--no-compare", "--json").stdout)
    assert out["compared"] is False and out["identical"] is None
    assert out["last_result"]["result"] == "SUCCESS"


def test_progress_bar_only_on_request_and_on_stderr(ascent_trace):
    done = ipd("replay", str(ascent_trace), "--progress")
    assert done.returncode == 0 and done.stdout.startswith("replayed ")
    plain = ipd("replay", str(ascent_trace))
    assert plain.stderr == ""  # stderr is a pipe here: no bar unless asked
