"""Issue 14 item 6: a campaign that cannot start leaves the last one's files; Ctrl-C writes the
summary of the runs that finished and says so. ``ipd campaign`` as a subprocess."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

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


def _sigint_as_at_a_terminal() -> None:
    """The campaign's SIGINT at its default, as under a terminal's Ctrl-C, whatever the test runner
    inherited: a shell's background job ignores SIGINT and so would its children (that campaign is
    stopped by SIGTERM: the test below with SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_writes_the_summary_of_what_finished(tmp_path):
    out = tmp_path / "c"
    argv = [*IPD, "campaign", "--runs", "60", "--seed", "1", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_as_at_a_terminal
    )
    runs = out / "runs.jsonl"
    _wait_for_lines(runs, 2, proc)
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
        "by": "SIGINT",
    }
    assert summary["successes"] == sum(r["success"] for r in finished)


# A campaign whose runs are stand-ins (the world is not what is tested here): each run sleeps
# SLEEP_S and succeeds, except the run with seed DIE_SEED, whose worker process calls os._exit(3).
# Local workers are forked, so they inherit the stand-in.
STAND_IN = """
import os, sys, time
import ipd.service.simulate as simulate
from ipd.cli import main

DIE_SEED, SLEEP_S = int(sys.argv[1]), float(sys.argv[2])

def run_behavior(direction, params, *, seed, **kwargs):
    if seed == DIE_SEED:
        os._exit(3)
    time.sleep(SLEEP_S)
    n = params.steps
    return {"result": "SUCCESS", "steps": n, "steps_counted": n, "steps_true": n, "hazards": [],
            "reason": "", "protocol": 1, "direction": direction, "final_heading_error_deg": 0.0}

simulate.run_behavior = run_behavior
sys.exit(main(sys.argv[3:]))
"""


def _stand_in(out, runs: int, *, die_run: int | None, sleep_s: float, workers: int = 2, **popen):
    from ipd.lab.campaign import run_seed

    die_seed = -1 if die_run is None else run_seed(5, die_run)
    argv = [sys.executable, "-c", STAND_IN, str(die_seed), str(sleep_s), "campaign", "--runs", str(runs),
            "--seed", "5", "--workers", str(workers), "--out", str(out)]  # fmt: skip
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def _wait_for_lines(runs, n: int, proc) -> None:
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not (runs.exists() and runs.read_text().count("\n") >= n):
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)


def test_a_run_whose_worker_exits_is_an_error_run_and_the_others_go_on(tmp_path):
    out = tmp_path / "c"
    proc = _stand_in(out, 8, die_run=2, sleep_s=0.05)
    stdout, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 1 and "Traceback" not in stderr, stderr
    recs = {r["run"]: r for r in map(json.loads, (out / "runs.jsonl").read_text().splitlines())}
    assert sorted(recs) == list(range(8))
    assert recs[2]["result"] == "ERROR" and not recs[2]["success"]
    assert recs[2]["reason"] == "WorkerDied: worker process died (exit code 3)"
    assert all(recs[i]["success"] for i in recs if i != 2)  # its neighbours in the pool were not hit
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["runs"], summary["successes"], summary["errors"]) == (8, 7, 1)
    assert summary["failure_classes"] == {
        "error: WorkerDied: worker process died (exit code 3)": {
            "count": 1, "runs": [2], "seeds": [recs[2]["seed"]]
        }
    }  # fmt: skip
    assert "8 runs, 7 successes" in stdout


def _workers_of(pid: int) -> list[int]:
    """The child processes of ``pid`` (of any of its threads: the pool forks from its own)."""
    children: list[int] = []
    for task in (Path("/proc") / str(pid) / "task").iterdir():
        children += [int(c) for c in (task / "children").read_text().split()]
    return children


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_a_worker_killed_by_sigkill_is_an_error_run_and_the_campaign_goes_on(tmp_path):
    out = tmp_path / "c"
    runs = out / "runs.jsonl"
    proc = _stand_in(out, 6, die_run=None, sleep_s=1.0, workers=1)
    _wait_for_lines(runs, 2, proc)
    before = {json.loads(x)["run"] for x in runs.read_text().splitlines()}
    (worker,) = _workers_of(proc.pid)
    os.kill(worker, signal.SIGKILL)  # as the OOM killer does
    _, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 1 and "Traceback" not in stderr, stderr
    recs = {r["run"]: r for r in map(json.loads, runs.read_text().splitlines())}
    assert sorted(recs) == list(range(6))  # the runs before stayed, the runs after ran
    (dead,) = [r for r in recs.values() if r["result"] == "ERROR"]
    assert dead["run"] not in before
    assert dead["reason"] == "WorkerDied: worker process died (killed by SIGKILL)"
    assert dead["reproduce"].startswith("ipd sim ")
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["runs"], summary["successes"], summary["errors"]) == (6, 5, 1)
    assert [f["run"] for f in summary["failures"]] == [dead["run"]]


def test_sigterm_writes_the_summary_of_what_finished_even_with_sigint_ignored(tmp_path):
    """As a campaign started with ``&`` from a script: SIGINT ignored, stopped with ``kill``."""
    out = tmp_path / "c"
    runs = out / "runs.jsonl"
    ignore_sigint = lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)  # noqa: E731
    proc = _stand_in(out, 200, die_run=None, sleep_s=0.2, preexec_fn=ignore_sigint)
    _wait_for_lines(runs, 3, proc)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr and "interrupted:" in stderr and "(SIGTERM)" in stderr
    finished = [json.loads(x) for x in runs.read_text().splitlines()]
    summary = json.loads((out / "summary.json").read_text())
    assert 3 <= len(finished) < 200
    assert summary["interrupted"] == {"finished": len(finished), "of": 200, "by": "SIGTERM"}
    assert summary["runs"] == summary["successes"] == len(finished)
