"""``ipd campaign --executor dask://HOST:PORT`` against a Dask LocalCluster started here: the same
runs as local processes, and an unreachable scheduler is a one-line error."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import distributed  # in the test extra, so `make test` runs this against a real cluster

IPD = str(Path(sys.executable).with_name("ipd"))


def _campaign(out: Path, *extra: str) -> subprocess.CompletedProcess:
    argv = [IPD, "campaign", "--runs", "4", "--seed", "21", "--out", str(out), *extra]
    return subprocess.run(argv, capture_output=True, text=True, timeout=300)


def _runs(out: Path) -> list[dict]:
    return sorted(
        (json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()), key=lambda r: r["run"]
    )


def test_dask_cluster_gives_the_same_runs_as_local_processes(tmp_path):
    # One worker thread in this process: the runs share the py_trees blackboard, so one at a time.
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:  # fmt: skip
        host_port = cluster.scheduler_address.removeprefix("tcp://")
        dask = _campaign(tmp_path / "dask", "--executor", f"dask://{host_port}")
        assert dask.returncode in (0, 1), dask.stderr
    local = _campaign(tmp_path / "local", "--workers", "2")
    assert local.returncode == dask.returncode
    assert _runs(tmp_path / "dask") == _runs(tmp_path / "local")
    summary = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert summary["runs"] == 4 and summary["config"]["executor"] == f"dask://{host_port}"


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = _campaign(tmp_path / "o", "--executor", f"dask://127.0.0.1:{port}", "--connect-timeout", "2")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "cannot reach the scheduler" in proc.stderr
