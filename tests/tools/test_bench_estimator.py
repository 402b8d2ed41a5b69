"""``tools/bench_estimator.py`` as a subprocess: it records the estimator's calls in a closed-loop
climb, replays them to the same estimates and reports the cost as JSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "tools" / "bench_estimator.py"


def test_it_replays_a_short_climb_and_reports_the_cost():
    argv = [sys.executable, str(TOOL), "--steps", "2", "--repeat", "1"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["steps"] == 2 and out["updates"] > 500  # an ascent and a descent at 20 Hz
    assert out["us_per_update_best"] > 0 and out["us_per_update_median"] >= out["us_per_update_best"]
    assert 1 <= out["support_cells_p50"] <= out["support_cells_p95"]


def test_bad_arguments_are_refused():
    argv = [sys.executable, str(TOOL), "--repeat", "0"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--repeat" in done.stderr
