"""A trace recorded by earlier trees (tree revision 1: before issue 12's evidence checks, recorded by
``ipd sim --record`` before the one closed loop) is told apart from a fault, and the documented
converter (``ipd replay OLD --record NEW``) turns it into a trace today's controller replays exactly."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

from seeing_helpers import ipd, lines_of

from ipd.trees import TREES_REVISION

DATA = Path(__file__).parent / "data" / "ascent_recorded_before_closed_loop.jsonl.gz"


def _old(tmp_path: Path) -> Path:
    trace = tmp_path / "old.jsonl"
    trace.write_bytes(gzip.decompress(DATA.read_bytes()))
    return trace


def test_replaying_a_trace_of_earlier_trees_names_the_revision_and_the_converter(tmp_path):
    trace = _old(tmp_path)
    assert "trees_revision" not in lines_of(trace)[0]  # recorded before revisions were kept: 1
    done = ipd("replay", str(trace), "--json")
    assert done.returncode == 1, done.stdout + done.stderr
    report = json.loads(done.stdout)
    assert report["identical"] is False
    assert report["recorded_trees_revision"] == 1 and report["trees_revision"] == TREES_REVISION
    assert "recorded by tree revision 1" in done.stderr and "--record" in done.stderr


def test_the_converter_keeps_every_input_and_the_result_replays_exactly(tmp_path):
    old = _old(tmp_path)
    new = tmp_path / "new.jsonl"
    done = ipd("replay", str(old), "--record", str(new), "--json")
    assert done.returncode == 0, done.stdout + done.stderr
    conversion = json.loads(done.stdout)
    assert conversion["from_trees_revision"] == 1 and conversion["trees_revision"] == TREES_REVISION
    old_ticks = [line for line in lines_of(old) if line["kind"] == "tick"]
    new_lines = lines_of(new)
    new_ticks = [line for line in new_lines if line["kind"] == "tick"]
    assert conversion["ticks"] == len(new_ticks) == len(old_ticks)
    for a, b in zip(old_ticks, new_ticks, strict=True):  # the inputs, byte for byte as values
        assert (a["tick"], a["t"], a["frame"], a["inbound"]) == (b["tick"], b["t"], b["frame"], b["inbound"])
    change = conversion["first_command_change"]
    if change is not None:  # the first command that differs is named, and every one before it is equal
        pairs = zip(old_ticks, new_ticks, strict=True)
        assert all(a["command"] == b["command"] for a, b in pairs if a["tick"] < change["tick"])
        at = next(a for a in old_ticks if a["tick"] == change["tick"])
        assert at["command"] == change["recorded"] != change["converted"]
    header = new_lines[0]
    assert header["trees_revision"] == TREES_REVISION and header["converted_from"]["trees_revision"] == 1
    again = ipd("replay", str(new), "--json")
    assert again.returncode == 0, again.stdout + again.stderr
    assert json.loads(again.stdout)["identical"] is True


def test_the_converter_refuses_to_write_over_a_trace(tmp_path):
    old = _old(tmp_path)
    onto_itself = ipd("replay", str(old), "--record", str(old))
    assert onto_itself.returncode == 2 and "trace being converted" in onto_itself.stderr
    taken = tmp_path / "taken.jsonl"
    taken.write_text("keep me\n")
    refused = ipd("replay", str(old), "--record", str(taken))
    assert refused.returncode == 2 and "--overwrite" in refused.stderr
    assert taken.read_text() == "keep me\n"
