"""``ipd campaign`` as a subprocess: outputs, determinism across worker counts, reproduction of a run
by its ``ipd sim`` command, the progress bar only on a terminal, and bad arguments."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import threading
from pathlib import Path

import pytest

IPD = str(Path(sys.executable).with_name("ipd"))
N, SEED = 6, 3
SUMMARY_KEYS = {
    "runs", "successes", "success_rate", "by_protocol", "by_direction", "count_errors",
    "final_heading_error_deg", "hazards_by_kind", "failure_classes", "failures", "errors", "wall_time_s",
}  # fmt: skip


def campaign(out: Path, *extra: str, runs: int = N, seed: int = SEED) -> subprocess.CompletedProcess:
    argv = [IPD, "campaign", "--runs", str(runs), "--seed", str(seed), "--out", str(out), *extra]
    return subprocess.run(argv, capture_output=True, text=True, timeout=300)


def lines(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    out = tmp_path_factory.mktemp("k2")
    return campaign(out, "--workers", "2", "--slip-rate", "0.5"), out


def test_writes_one_line_per_run_and_a_summary(two_workers):
    proc, out = two_workers
    assert proc.returncode in (0, 1), proc.stderr
    recs = lines(out)
    assert sorted(r["run"] for r in recs) == list(range(N))
    summary = json.loads((out / "summary.json").read_text())
    assert summary.keys() >= SUMMARY_KEYS
    assert summary["runs"] == N
    assert summary["successes"] == sum(r["success"] for r in recs)
    assert summary["success_rate"] == pytest.approx(summary["successes"] / N, abs=1e-4)
    assert proc.returncode == (0 if summary["successes"] == N else 1)
    failed = {r["run"]: r for r in recs if not r["success"]}
    assert {f["run"] for f in summary["failures"]} == failed.keys()
    for f in summary["failures"]:
        assert f["seed"] == failed[f["run"]]["seed"] and f["reproduce"] == failed[f["run"]]["reproduce"]
    assert summary["by_direction"].keys() <= {"ascend", "descend"}
    assert sum(g["runs"] for g in summary["by_direction"].values()) == N
    assert summary["config"]["slip_rate"] == 0.5


def test_piped_output_is_one_line_and_no_progress_bar(two_workers):
    proc, out = two_workers
    assert proc.stderr == ""
    assert proc.stdout.count("\n") == 1 and "\x1b" not in proc.stdout
    assert str(out / "summary.json") in proc.stdout


def test_same_seed_same_runs_whatever_the_worker_count(two_workers, tmp_path):
    _, out2 = two_workers
    proc = campaign(tmp_path, "--workers", "1", "--slip-rate", "0.5")
    assert proc.returncode in (0, 1), proc.stderr
    by_run = lambda recs: sorted(recs, key=lambda r: r["run"])  # noqa: E731
    assert by_run(lines(tmp_path)) == by_run(lines(out2))


def test_a_run_is_reproduced_by_its_ipd_sim_command_and_recorded(two_workers, tmp_path):
    """The reproduce line gives the run exactly, and with ``--record`` the same run as a trace that
    replays exactly: a campaign run is the service's closed loop, so a failure can be replayed."""
    _, out = two_workers
    recs = sorted(lines(out), key=lambda r: r["run"])
    # a failure if there is one (the interesting case), and a run with slips
    failures = [r for r in recs if not r["success"]]
    slipped = [r for r in recs if r["scenario"]["slips"] and r not in failures[:1]]
    for rec in (failures[:1] + slipped[:1]) or recs[:2]:
        argv = shlex.split(rec["reproduce"])
        assert argv[:2] == ["ipd", "sim"] and "--json" in argv
        trace = tmp_path / f"run{rec['run']}.jsonl"
        proc = subprocess.run(
            [IPD, *argv[1:], "--record", str(trace)], capture_output=True, text=True, timeout=300
        )
        assert proc.returncode == (0 if rec["result"] == "SUCCESS" else 1), proc.stderr
        sim = json.loads(proc.stdout)
        assert sim.pop("trace") == str(trace)
        assert sim == {k: rec[k] for k in sim}  # every field of the sim summary, exactly
        replay = subprocess.run([IPD, "replay", str(trace)], capture_output=True, text=True, timeout=300)
        assert replay.returncode == 0, replay.stdout + replay.stderr


def test_progress_bar_on_a_terminal(tmp_path):
    master, slave = os.openpty()
    argv = [IPD, "campaign", "--runs", "2", "--seed", "9", "--workers", "1", "--out", str(tmp_path)]
    env = {**os.environ, "COLUMNS": "100", "TERM": "xterm"}
    seen = bytearray()

    def read_terminal() -> None:  # drained while the campaign runs: a full pty would block its writes
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # EIO once the campaign has closed its end
                return
            if not chunk:
                return
            seen.extend(chunk)

    reader = threading.Thread(target=read_terminal, daemon=True)
    reader.start()
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=slave, text=True, env=env) as p:
        os.close(slave)
        stdout = p.stdout.read()
        p.wait(timeout=600)
    reader.join(timeout=10)
    os.close(master)
    assert p.returncode in (0, 1)
    assert b"campaign" in seen and b"2/2" in seen  # the bar, drawn on the terminal
    assert "\x1b" not in stdout and stdout.count("\n") == 1  # stdout stays clean


@pytest.mark.parametrize(
    "extra",
    [
        ["--runs", "0", "--seed", "1"],
        ["--runs", "2", "--seed", "-1"],
        ["--runs", "2", "--seed", "1", "--workers", "0"],
        ["--runs", "2", "--seed", "1", "--slip-rate", "1.5"],
        ["--runs", "2", "--seed", "1", "--executor", "spark://x:1"],
        ["--runs", "2", "--seed", "1", "--executor", "dask://host"],
        ["--runs", "two", "--seed", "1"],
        ["--seed", "1"],
    ],
    ids=["runs0", "seed-neg", "workers0", "rate", "executor", "dask-noport", "runs-nan", "no-runs"],
)
def test_bad_arguments_one_line_exit_2(extra, tmp_path):
    proc = subprocess.run(
        [IPD, "campaign", "--out", str(tmp_path / "o"), *extra], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()
    if "--runs" in extra and "two" not in extra:  # ours, not argparse's usage block
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("ipd campaign: ")


def test_out_is_a_file_exit_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    proc = subprocess.run(
        [IPD, "campaign", "--runs", "1", "--seed", "1", "--out", str(f)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not a folder" in proc.stderr
