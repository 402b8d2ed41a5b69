"""``ipd export TRACE -o FILE.mcap``: a recorded simulated climb reads back with the mcap reader to the
trace's values, tick for tick, and the MCAP file replays and plots as the trace does."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from foxglove_helpers import ipd, read_mcap, record_climb

from ipd.core.profile import ANDROS
from ipd.observe.replay import load_trace

pytest.importorskip("mcap")


@pytest.fixture(scope="module")
def climb(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    tmp = tmp_path_factory.mktemp("export")
    trace = record_climb(tmp / "climb.jsonl")
    out = tmp / "climb.mcap"
    done = ipd("export", str(trace), "-o", str(out), "--json")
    assert done.returncode == 0, done.stderr
    return trace, out, json.loads(done.stdout)


def _latest_at(items: list, ns: int) -> object:
    """The last message of a topic stamped at or before ``ns`` (what Foxglove shows at that time)."""
    found = None
    for log_time, _, message in items:
        if log_time > ns:
            break
        found = message
    return found


def test_every_tick_reads_back_with_the_trace_values(climb: tuple[Path, Path, dict]) -> None:
    trace_path, out, report = climb
    trace = load_trace(trace_path)
    topics = read_mcap(out)
    n = len(trace.ticks)
    assert report["ticks"] == n and report["truth"] == "whole run"
    for topic in ("/ipd/sensors", "/ipd/percepts", "/ipd/command", "/ipd/lifecycle", "/ipd/truth"):
        assert len(topics[topic]) == n, topic
    tree_msgs = topics["/ipd/tree"]
    for i, (item, rows) in enumerate(zip(trace.ticks, trace.each_tree_rows(), strict=True)):
        line, ns = item.line, round(item.t * 1e9)
        for topic in ("/ipd/sensors", "/ipd/percepts", "/ipd/command", "/ipd/lifecycle"):
            assert topics[topic][i][0] == ns, (topic, i)  # stamped with the tick's time
        assert topics["/ipd/sensors"][i][2] == line["frame"]
        percepts = topics["/ipd/percepts"][i][2]
        assert {k: percepts[k] for k in line["percepts"]} == line["percepts"]
        assert percepts["d2_threshold"] == -0.2  # thesis 4.1.2
        command = topics["/ipd/command"][i][2]
        assert {k: command[k] for k in line["command"]} == line["command"]
        assert command["teleop"] == line["teleop"]
        life = topics["/ipd/lifecycle"][i][2]
        for key in ("tick", "state", "status_code", "behaviour", "params", "stage", "stage_name", "events"):
            assert life[key] == line.get(key), (i, key)
        assert _latest_at(tree_msgs, ns)["rows"] == rows  # the tree as ipd dot / plot fold it
    # JAUS in and out: one message per recorded datagram, decoded, its hex verbatim
    inbound = [d for item in trace.ticks for d in item.line["inbound"]]
    outbound = [d for item in trace.ticks for d in item.line["outbound"]]
    got_in, got_out = [m for _, _, m in topics["/ipd/jaus/in"]], [m for _, _, m in topics["/ipd/jaus/out"]]
    assert [m["hex"] for m in got_in] == [d["hex"] for d in inbound]
    assert [m["hex"] for m in got_out] == [d["hex"] for d in outbound]
    assert [m["message"] for m in got_in] == ["RequestComponentControl", "SetBehavior"]
    assert got_in[1]["decoded"]["fields"]["parameter_3"] == 3  # the steps commanded


def test_the_world_truth_is_the_recorded_world(climb: tuple[Path, Path, dict]) -> None:
    trace_path, out, _ = climb
    trace = load_trace(trace_path)
    truth = [m for _, _, m in read_mcap(out)["/ipd/truth"]]
    # the compass pitch (measured, noisy) follows the true chassis pitch of the re-simulated world,
    # up to the TCM2's inclinometer range, where it saturates (profile.inclinometer_range_deg)
    limit = ANDROS.inclinometer_range_deg
    errors = [
        abs(max(-limit, min(limit, tr["pitch_deg"])) - item.line["frame"]["pitch_deg"])
        for tr, item in zip(truth, trace.ticks, strict=True)
        if item.line["frame"]["pitch_deg"] is not None
    ]
    assert max(errors) < 5.0
    assert max(tr["pitch_deg"] for tr in truth) > 20.0  # it did climb
    assert truth[0]["nosings_passed"] == 0 and truth[-1]["nosings_passed"] == 3
    assert truth[-1]["on_landing"] and truth[-1]["hazards"] == []
    assert trace.ticks[-1].line["last_result"]["steps"] == 3


def test_the_scene_has_the_stairs_once_and_the_robot_every_tick(climb: tuple[Path, Path, dict]) -> None:
    trace_path, out, _ = climb
    topics = read_mcap(out)
    (stairs,) = [m for _, _, m in topics["/ipd/scene/stairs"]]
    cubes = stairs["entities"][0]["cubes"]
    assert len(cubes) == 3
    assert [round(c["size"]["z"] / 0.0254, 6) for c in cubes] == [7.0, 14.0, 21.0]  # k * rise
    robots = [m["entities"][0] for _, _, m in topics["/ipd/scene/robot"]]
    assert len(robots) == len(load_trace(trace_path).ticks)
    truth = [m for _, _, m in topics["/ipd/truth"]]
    for robot, tr in zip(robots, truth, strict=True):
        q = robot["cubes"][0]["pose"]["orientation"]
        assert math.isclose(sum(v * v for v in q.values()), 1.0, rel_tol=1e-9)
        # a nose-up pitch about +y is negative: q = (0, sin(-theta/2), 0, cos(-theta/2)), facing +x
        assert math.isclose(math.degrees(-2 * math.atan2(q["y"], q["w"])), tr["pitch_deg"], abs_tol=1e-6)
        front = robot["lines"][0]["points"]  # a line list: axle, tip on one side, then the other
        for axle, tip in (front[:2], front[2:]):
            length = math.dist((axle["x"], axle["z"]), (tip["x"], tip["z"]))
            assert math.isclose(length, 16.0 * 0.0254, abs_tol=2e-4)  # the profile's flipper, to 0.1 mm


def test_the_mcap_replays_draws_and_plots_like_the_trace(
    climb: tuple[Path, Path, dict], tmp_path: Path
) -> None:
    trace_path, out, _ = climb
    done = ipd("replay", str(out), "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["identical"] is True and report["ticks"] == len(load_trace(trace_path).ticks)
    dots = [ipd("dot", "--trace", str(path), "--tick", "300") for path in (trace_path, out)]
    assert dots[0].returncode == dots[1].returncode == 0
    assert dots[0].stdout == dots[1].stdout and "tick 300" in dots[0].stdout
    png = tmp_path / "plot.png"
    done = ipd("plot", str(out), "-o", str(png))
    assert done.returncode == 0, done.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("output", "why"),
    [
        ("climb.txt", "unknown suffix .txt (this writes .mcap)"),
        ("missing/dir/climb.mcap", "does not exist"),
        ("adir.mcap", "is a folder"),
    ],
)
def test_a_bad_output_path_is_one_line_and_exit_2(
    climb: tuple[Path, Path, dict], tmp_path: Path, output: str, why: str
) -> None:
    trace_path = climb[0]
    (tmp_path / "adir.mcap").mkdir()
    target = str(tmp_path / output)
    done = ipd("export", str(trace_path), "-o", target)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and why in done.stderr
    assert not (tmp_path / "missing").exists()


def test_format_flag_allows_another_suffix_and_a_bad_trace_is_exit_2(
    climb: tuple[Path, Path, dict], tmp_path: Path
) -> None:
    out = tmp_path / "climb.bin"
    done = ipd("export", str(climb[0]), "-o", str(out), "--format", "mcap")
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89MCAP0\r\n"
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"version": 2, "kind": "header"}\n{"kind": "tick", "tick": 0}\n')
    done = ipd("export", str(bad), "-o", str(tmp_path / "bad.mcap"))
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    binary = tmp_path / "binary.jsonl"
    binary.write_bytes(bytes(range(256)) * 4)
    done = ipd("export", str(binary), "-o", str(tmp_path / "binary.mcap"))
    assert done.returncode == 2 and "not a text file" in done.stderr
    assert not (tmp_path / "binary.mcap").exists()  # nothing half-written left behind
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    done = ipd("replay", str(junk))
    assert done.returncode == 2 and "junk.mcap" in done.stderr


def test_a_run_the_header_does_not_describe_stops_the_truth_where_it_diverges(tmp_path: Path) -> None:
    """A scripted slip is not in the trace header: the re-simulated world leaves the recorded one."""
    trace = record_climb(tmp_path / "slip.jsonl", "--slip", "yaw@5:15", "--max-time", "20")
    out = tmp_path / "slip.mcap"
    done = ipd("export", str(trace), "-o", str(out), "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["truth"].startswith("to tick ")
    diverged = int(report["truth"].split()[-1])
    assert 0 < diverged <= 5 * 20 + 2  # on or just after the slip at t = 5 s (a compass sample later)
    assert len(read_mcap(out)["/ipd/truth"]) == diverged
    assert "differs from the recording" in done.stderr
