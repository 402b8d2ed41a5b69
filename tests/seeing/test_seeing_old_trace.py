"""A trace recorded before the one closed loop (``ipd sim --record`` of the separate recorded loop)
still replays exactly: the controller, its record and the trace format are unchanged by it."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

from seeing_helpers import ipd

DATA = Path(__file__).parent / "data" / "ascent_recorded_before_closed_loop.jsonl.gz"


def test_a_trace_recorded_before_the_closed_loop_replays_exactly(tmp_path):
    trace = tmp_path / "old.jsonl"
    trace.write_bytes(gzip.decompress(DATA.read_bytes()))
    done = ipd("replay", str(trace), "--json")
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout)
    assert report["identical"] and report["ticks"] > 1000
    assert report["last_result"]["result"] == "SUCCESS" and report["last_result"]["steps"] == 2
