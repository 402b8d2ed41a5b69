"""Issue 14 item 6: a campaign that cannot start leaves the last one's files; Ctrl-C writes the
summary of the runs that finished and says so. ``ipd campaign`` as a subprocess."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

IPD = [sys.executable, "-m", "ipd"]


def test_a_failed_start_leaves_the_last_campaign_as_it_was(tmp_path):
    out = tmp_path / "c"
    out.mkdir()
    (out / "runs.jsonl").write_text('{"run": 0}\n')
    (out / "summary.json").write_text('{"runs": 1}\n')
    argv = [*IPD, "campaign", "--runs", "2", "--seed", "0", "--out", str(out)]
    done = subprocess.run([*argv, "--executor", "dask://127.0.0.1:1", "--connect-timeout", "1"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "cannot reach the scheduler" in done.stderr
    assert (out / "runs.jsonl").read_text() == '{"run": 0}\n'
    assert (out / "summary.json").read_text() == '{"runs": 1}\n'


def test_ctrl_c_writes_the_summary_of_what_finished(tmp_path):
    out = tmp_path / "c"
    argv = [*IPD, "campaign", "--runs", "60", "--seed", "1", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not (runs.exists() and runs.read_text().count("\n") >= 2):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted:" in stderr and "summary.json" in stderr
    finished = [json.loads(x) for x in runs.read_text().splitlines()]
    summary = json.loads((out / "summary.json").read_text())
    assert 2 <= len(finished) < 60
    assert summary["runs"] == len(finished) and summary["interrupted"] == {
        "finished": len(finished),
        "of": 60,
    }
    assert summary["successes"] == sum(r["success"] for r in finished)
