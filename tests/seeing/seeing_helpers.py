"""Helpers for the tests of seeing and replaying (imported by name: this folder has no __init__)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

STAIRS = {"rise": "7", "run": "11", "steps": "3", "heading": "90"}


def ipd(
    *args: str, env: dict[str, str] | None = None, timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    """``ipd ARGS`` as a subprocess of this interpreter."""
    return subprocess.run(
        [sys.executable, "-m", "ipd", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env if env is not None else os.environ.copy(),
    )


def lines_of(path: Path) -> list[dict]:
    return [json.loads(text) for text in path.read_text().splitlines()]


def write_lines(path: Path, lines: list[dict]) -> None:
    path.write_text("".join(json.dumps(line, separators=(",", ":")) + "\n" for line in lines))
