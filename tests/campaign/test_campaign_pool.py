"""``ipd.lab.campaign.LocalPool``: worker processes that survive a worker's death (real processes)."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import as_completed

import pytest

from ipd.lab.campaign import LocalPool, WorkerDied, describe_exit


def _task(i: int) -> int:
    if i == 3:
        os._exit(7)
    if i == 5:
        os.kill(os.getpid(), signal.SIGKILL)
    if i == 6:
        raise ValueError("six")
    return i * i


def test_a_dead_worker_fails_its_own_task_only():
    pool = LocalPool(2)
    futures = {pool.submit(_task, i): i for i in range(12)}
    got = {}
    for fut in as_completed(futures, timeout=120):
        try:
            got[futures[fut]] = fut.result()
        except Exception as exc:
            got[futures[fut]] = exc
    pool.shutdown()
    assert {i: v for i, v in got.items() if i not in (3, 5, 6)} == {
        i: i * i for i in range(12) if i not in (3, 5, 6)
    }
    assert isinstance(got[3], WorkerDied) and got[3].exitcode == 7
    assert str(got[3]) == "worker process died (exit code 7)"
    assert isinstance(got[5], WorkerDied) and str(got[5]) == "worker process died (killed by SIGKILL)"
    assert isinstance(got[6], ValueError)  # an exception is the task's, the worker lives on
    assert sorted(pool.deaths) == [
        "worker process died (exit code 7)",
        "worker process died (killed by SIGKILL)",
    ]


def test_many_tasks_and_shutdown_cancels_and_terminates():
    pool = LocalPool(2)
    assert sorted(f.result() for f in as_completed([pool.submit(abs, -i) for i in range(3000)])) == list(
        range(3000)
    )
    pool.shutdown()
    pool = LocalPool(1)
    running, queued = pool.submit(time.sleep, 600), pool.submit(time.sleep, 600)
    while not running.running():
        time.sleep(0.01)
    pool.shutdown(wait=True, cancel_futures=True)  # returns: the sleeping worker was terminated
    assert queued.cancelled()
    with pytest.raises(RuntimeError, match="terminated"):
        running.result(timeout=10)
    with pytest.raises(RuntimeError):
        pool.submit(abs, 1)


def test_describe_exit():
    assert describe_exit(-signal.SIGTERM) == "killed by SIGTERM"
    assert describe_exit(3) == "exit code 3"
