"""Shared fixtures: a simulated ascent and descent recorded by ``ipd sim --record`` (as a subprocess)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from seeing_helpers import STAIRS, ipd


def _record(tmp_path_factory: pytest.TempPathFactory, direction: str) -> Path:
    path = tmp_path_factory.mktemp(direction) / f"{direction}.jsonl"
    done = ipd(
        "sim", direction, "--seed", "3", "--json", "--record", str(path),
        *(x for k, v in STAIRS.items() for x in (f"--{k}", v)),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["result"] == "SUCCESS" and summary["trace"] == str(path)
    return path


@pytest.fixture(scope="session")
def ascent_trace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _record(tmp_path_factory, "ascend")


@pytest.fixture(scope="session")
def descent_trace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _record(tmp_path_factory, "descend")
