"""``tools/compare_worlds.py`` as a subprocess on 2 short runs: the same scenarios in both worlds,
its JSON and its markdown tables agree with each other and with the runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "tools" / "compare_worlds.py"


def test_help():
    done = subprocess.run([sys.executable, str(TOOL), "--help"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    for flag in ("--runs", "--seed", "--workers", "--out", "--counter", "--steps"):
        assert flag in done.stdout


def test_two_runs_in_both_worlds(tmp_path):
    out = tmp_path / "cmp.json"
    argv = [sys.executable, str(TOOL), "--runs", "2", "--seed", "3", "--workers", "1", "--steps", "2-3",
            "--counter", "estimator", "--out", str(out)]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    assert result["runs"] == 2 and result["config"]["steps"] == [2, 3]
    pairs = result["pairs"]
    assert [p["run"] for p in pairs] == [0, 1]
    for p in pairs:  # the same scenario: one run seed, one reproduce line per world
        k, ph = p["kinematic"]["reproduce"], p["physics"]["reproduce"]
        assert f"--seed {p['seed']}" in k and f"--seed {p['seed']}" in ph
        assert "--world physics" in ph and "--world" not in k
        assert k.split("--seed")[0] == ph.split("--seed")[0]  # direction, rise, run, steps, heading
    for w in ("kinematic", "physics"):
        assert result["successes"][w] == sum(p[w]["success"] for p in pairs)
        assert result["summaries"][w]["runs"] == 2
        assert result["summaries"][w]["successes"] == result["successes"][w]
    assert sum(result["agreement"].values()) == 2
    assert sum(g["runs"] for g in result["by_protocol"].values()) == 2
    for c, by_world in result["failure_classes"].items():
        for w in ("kinematic", "physics"):
            assert by_world[w] == sum(p[w]["failure_class"] == c for p in pairs)
    table = done.stdout
    assert (
        "| | kinematic | physics |" in table and "| both | only kinematic | only physics | neither |" in table
    )
    a = result["agreement"]
    assert f"| {a['both']} | {a['only_kinematic']} | {a['only_physics']} | {a['neither']} |" in table
