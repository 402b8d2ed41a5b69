"""``ipd campaign --world physics --executor dask://HOST:PORT`` against a real ``dask scheduler`` and
``dask worker`` (separate processes, as on a cluster): the same runs as the local pool."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("mujoco")

BIN = Path(sys.executable).parent
IPD = str(BIN / "ipd")
CAMPAIGN = ["campaign", "--world", "physics", "--runs", "2", "--seed", "3", "--steps", "2-3"]


def _runs(out: Path) -> list[dict]:
    return sorted(
        (json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()), key=lambda r: r["run"]
    )


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and one single-threaded worker process; their address as HOST:PORT."""
    info = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = [
        "scheduler",
        "--host",
        "127.0.0.1",
        "--port",
        "0",
        "--no-dashboard",
        "--scheduler-file",
        str(info),
    ]
    procs = [subprocess.Popen([str(BIN / "dask"), *scheduler], **quiet)]
    try:
        deadline = time.monotonic() + 120
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        worker = ["worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard"]
        procs.append(subprocess.Popen([str(BIN / "dask"), *worker], **quiet))
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=120)
        yield address.removeprefix("tcp://")
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            p.wait(timeout=60)


def test_physics_world_on_a_dask_cluster_gives_the_local_runs(cluster, tmp_path):
    dask = subprocess.run([IPD, *CAMPAIGN, "--out", str(tmp_path / "dask"), "--executor", f"dask://{cluster}"],
                          capture_output=True, text=True, timeout=900)  # fmt: skip
    assert dask.returncode in (0, 1) and "Traceback" not in dask.stderr, dask.stderr
    local = subprocess.run([IPD, *CAMPAIGN, "--out", str(tmp_path / "local"), "--workers", "1"],
                           capture_output=True, text=True, timeout=900)  # fmt: skip
    assert local.returncode == dask.returncode, local.stderr
    runs = _runs(tmp_path / "dask")
    assert [r["run"] for r in runs] == [0, 1]
    assert all(r["scenario"]["world"] == "physics" and r["result"] != "ERROR" for r in runs)
    assert runs == _runs(tmp_path / "local")
    summary = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert summary["config"]["world"] == "physics" and summary["config"]["executor"] == f"dask://{cluster}"
