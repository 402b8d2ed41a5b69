"""Raw sensor logs (docs/replay.md) replayed with the behaviour and stairs given on the command line."""

from __future__ import annotations

import csv
import json

import pytest
from seeing_helpers import STAIRS, ipd, lines_of

from ipd.observe.replay import load_raw_log
from ipd.service.trace import TraceError

STAIRS_ARG = ",".join(STAIRS[k] for k in ("rise", "run", "steps", "heading"))
COLUMNS = (
    "t",
    "ir_front_adc",
    "ir_rear_adc",
    "dwt_front_v",
    "dwt_rear_v",
    "heading_deg",
    "pitch_deg",
    "roll_deg",
)


def _raw_rows(trace_path) -> list[dict]:
    """The sensor values of a recorded run, as a logger outside ipd would have written them."""
    return [
        {k: line["frame"][k] for k in COLUMNS} for line in lines_of(trace_path) if line.get("kind") == "tick"
    ]


def _write_csv(path, rows) -> None:
    with path.open("w", newline="") as f:
        f.write("# a raw log: one row a 20 Hz tick\n")
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)


@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
def test_raw_log_of_a_recorded_run_gives_the_same_run(ascent_trace, tmp_path, fmt):
    rows = _raw_rows(ascent_trace)
    log = tmp_path / f"log.{fmt}"
    if fmt == "csv":
        _write_csv(log, rows)
    else:
        log.write_text("".join(json.dumps(r) + "\n" for r in rows))
    retrace = tmp_path / "re.jsonl"
    done = ipd(
        "replay", str(log), "--behavior", "ascend", "--stairs", STAIRS_ARG, "--json", "--record", str(retrace)
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    recorded = [line for line in lines_of(ascent_trace) if line.get("kind") == "tick"]
    assert out["result"] == recorded[-1]["last_result"]["result"] == "SUCCESS"
    assert out["steps_counted"] == recorded[-1]["last_result"]["steps"]
    # The same controller on the same sensor values: the same commands, tick for tick, to completion.
    again = [line for line in lines_of(retrace) if line.get("kind") == "tick"]
    assert [line["command"] for line in again] == [line["command"] for line in recorded[: len(again)]]
    assert [line["stage_name"] for line in again] == [line["stage_name"] for line in recorded[: len(again)]]
    # ... and the re-execution is itself a trace that replays exactly.
    assert ipd("replay", str(retrace)).returncode == 0


def test_empty_cells_are_samples_not_received(tmp_path):
    log = tmp_path / "gaps.csv"
    log.write_text(
        "t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v,heading_deg\n"
        "0.00,100,101,2.0,2.0,90\n"
        "0.05,,,2.0,2.0,\n"
        "0.10,102,103,,,90.5\n"
    )
    frames = load_raw_log(log)
    assert [f.ir_age_s for f in frames] == [0.0, 0.05, 0.0]
    assert frames[1].ir_front_adc == 100  # the last value seen, flagged by its age
    assert frames[2].dwt_age_s == pytest.approx(0.05) and frames[1].compass_age_s == pytest.approx(0.05)
    assert frames[0].track_front_deg is not None and frames[0].ir_front_in is not None


@pytest.mark.parametrize(
    ("text", "where"),
    [
        (
            "t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v\n0,1,2,3,4\n",
            ":1: header row lacks column(s) heading_deg",
        ),
        ("t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v,heading_deg\n0,1,2,3,4,5\n0,x,2,3,4,5\n", ":3: "),
        (
            "t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v,heading_deg\n0,1,2,3,4,5\n0,1,2,3,4,5\n",
            ":3: t 0",
        ),
        (
            "t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v,heading_deg\n0,999,2,3,4,5\n",
            ":2: ir_front_adc",
        ),
    ],
)
def test_bad_raw_log_names_its_line(tmp_path, text, where):
    log = tmp_path / "bad.csv"
    log.write_text(text)
    with pytest.raises(TraceError, match=f"bad.csv{where}".replace("(", r"\(").replace(")", r"\)")):
        load_raw_log(log)
    done = ipd("replay", str(log), "--behavior", "ascend", "--stairs", STAIRS_ARG)
    assert done.returncode == 2 and done.stderr.count("\n") == 1


def test_raw_log_needs_behaviour_and_stairs(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v,heading_deg\n0,1,2,3,4,5\n")
    done = ipd("replay", str(log))
    assert done.returncode == 2 and "--behavior" in done.stderr
