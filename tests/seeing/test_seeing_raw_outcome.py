"""Issue 14 item 7: a raw-log replay whose behaviour does not succeed exits 1, not 0 (as ``ipd sim``)."""

from __future__ import annotations

import json

from seeing_helpers import ipd
from test_seeing_raw_log import STAIRS_ARG, _raw_rows, _write_csv


def test_raw_log_of_a_successful_run_exits_0_and_one_whose_ir_dies_exits_1(ascent_trace, tmp_path):
    rows = _raw_rows(ascent_trace)
    good = tmp_path / "good.csv"
    _write_csv(good, rows)
    done = ipd("replay", str(good), "--behavior", "ascend", "--stairs", STAIRS_ARG, "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["result"] == "SUCCESS"
    # The IR pair goes silent a third of the way up: past its timeout the IPD stops and fails.
    cut = len(rows) // 3
    dead = [{**r, "ir_front_adc": None, "ir_rear_adc": None} if i > cut else r for i, r in enumerate(rows)]
    bad = tmp_path / "bad.csv"
    _write_csv(bad, dead)
    done = ipd("replay", str(bad), "--behavior", "ascend", "--stairs", STAIRS_ARG, "--json")
    assert done.returncode == 1, done.stdout
    assert json.loads(done.stdout)["result"] != "SUCCESS"
    assert json.loads(done.stdout)["final_state"] == "Failure"
