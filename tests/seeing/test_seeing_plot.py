"""``ipd plot``: a trace on one time axis as a PNG."""

from __future__ import annotations

import pytest
from seeing_helpers import ipd

pytest.importorskip("matplotlib")  # the 'plot' extra; the 'test' extra installs it


def test_plot_writes_a_png(descent_trace, tmp_path):
    out = tmp_path / "descent.png"
    done = ipd("plot", str(descent_trace), "-o", str(out))
    assert done.returncode == 0, done.stderr
    data = out.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 10_000


def test_plot_a_window_and_bad_inputs(ascent_trace, tmp_path):
    out = tmp_path / "window.png"
    assert ipd("plot", str(ascent_trace), "-o", str(out), "--from", "2", "--until", "8").returncode == 0
    assert out.read_bytes().startswith(b"\x89PNG")
    empty = ipd("plot", str(ascent_trace), "-o", str(out), "--from", "9999")
    assert empty.returncode == 2 and empty.stderr.count("\n") == 1
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"version": 2, "kind": "header"}\n{"version": 2, "kind": "tick", "t":\n')
    done = ipd("plot", str(bad), "-o", str(out))
    assert done.returncode == 2 and "bad.jsonl:2" in done.stderr
