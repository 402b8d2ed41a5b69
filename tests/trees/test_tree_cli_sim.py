"""``ipd sim`` as a subprocess: the JSON summary's keys, slips, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

KEYS = {
    "result", "protocol", "stair_length_in", "pitch_deg", "critical_length_in", "steps_counted",
    "steps_true", "final_heading_error_deg", "max_skew_deg", "hazards", "sim_time_s", "ticks",
}  # fmt: skip


def ipd(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ipd", *args], capture_output=True, text=True, timeout=300)


def test_sim_json_summary_is_the_last_line():
    out = ipd("sim", "ascend", "--rise", "7", "--run", "11", "--steps", "2", "--heading", "30", "--json")
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(summary) >= KEYS
    assert summary["result"] == "SUCCESS" and out.returncode == 0
    assert summary["protocol"] == 1 and isinstance(summary["hazards"], list)


def test_sim_with_a_yaw_slip_and_the_thesis_controller_prints_a_summary():
    out = ipd(
        "sim", "ascend", "--rise", "7", "--run", "11", "--steps", "12", "--heading", "0",
        "--slip", "yaw:4:12", "--controller", "thesis", "--seed", "4",
    )  # fmt: skip
    assert "protocol 2" in out.stdout and "max skew" in out.stdout


@pytest.mark.parametrize(
    "bad", [["--slip", "yaw:x:3"], ["--slip", "spin:3:4"], ["--slip", "back:3:-2"], ["--steps", "0"]]
)
def test_bad_input_is_one_line_and_exit_2(bad):
    base = {"--rise": "7", "--run": "11", "--steps": "3", "--heading": "0"}
    args = ["sim", "ascend"]
    for k, v in base.items():
        if k not in bad:
            args += [k, v]
    out = ipd(*args, *bad)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
