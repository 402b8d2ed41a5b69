"""``ipd dot``: node status as fill colour, feedback and values; bare trees, trace ticks, svg, live."""

from __future__ import annotations

import http.server
import os
import re
import shutil
import threading

import pytest
from seeing_helpers import ipd, lines_of

from ipd.core.stair_geometry import StairParams
from ipd.observe.dot import STATUS_FILL, bare_rows, render, tree_dot
from ipd.observe.replay import load_trace

NODE = re.compile(r'^\s+n(\d+) \[label="(.*?)", fillcolor="(#[0-9a-f]+)"', re.M)


def _nodes(text: str) -> dict[int, tuple[str, str]]:
    return {int(m[1]): (m[2], m[3]) for m in NODE.finditer(text)}


def test_bare_tree_is_every_node_not_visited():
    rows = bare_rows("ascend", StairParams(7, 11, 3, 90))
    text = tree_dot(rows)
    nodes = _nodes(text)
    assert len(nodes) == len(rows)
    assert {fill for _, fill in nodes.values()} == {STATUS_FILL["INVALID"]}
    assert text.count(" -> ") == len(rows) - 1
    assert "Skew alignment guard" in text and "Stair counter guard" in text


def test_bare_tree_cli_both_behaviours():
    for behaviour in ("ascend", "descend"):
        done = ipd("dot", "--behavior", behaviour, "--stairs", "7,11,3,90")
        assert done.returncode == 0, done.stderr
        assert (
            done.stdout.startswith("digraph")
            and f"Set Behavior {1 if behaviour == 'ascend' else 2}" in done.stdout
        )


def test_trace_tick_shows_each_node_status_feedback_and_values(ascent_trace):
    trace = load_trace(ascent_trace)
    running = [item for item in trace.ticks if item.line.get("tree")]
    item = running[len(running) // 2]
    line, rows = item.line, trace.tree_rows(item)  # the trace's tree folded back into snapshot rows
    assert [r["status"][0] for r in rows] == [{"-": "I"}.get(c, c) for c in line["tree"]]
    done = ipd("dot", "--trace", str(ascent_trace), "--tick", str(line["tick"]))
    assert done.returncode == 0, done.stderr
    nodes = _nodes(done.stdout)
    tree_line = next(x for x in lines_of(ascent_trace) if x["kind"] == "tree")
    assert len(nodes) == len(rows) == len(tree_line["nodes"])
    for row in rows:
        label, fill = nodes[row["id"]]
        assert fill == STATUS_FILL[row["status"]]
        if row["feedback"]:
            assert row["feedback"][:20].replace('"', '\\"') in label
    counter = next(r for r in rows if r["type"] == "StairCounterGuard")
    assert f"steps = {counter['steps']}" in nodes[counter["id"]][0]
    assert counter["steps"] == line["percepts"]["step_count"]
    skew = next(r for r in rows if r["type"] == "SkewAlignmentGuard")
    assert "skew_deg = " in nodes[skew["id"]][0]
    assert f"tick {line['tick']}" in done.stdout  # the title names the tick


def test_at_seconds_picks_the_tick_at_or_before(ascent_trace):
    by_tick = ipd("dot", "--trace", str(ascent_trace), "--tick", "100").stdout
    by_time = ipd("dot", "--trace", str(ascent_trace), "--at", "5.02").stdout
    assert by_tick == by_time


def test_bad_choices_are_one_line_errors(ascent_trace, tmp_path):
    for args in (
        ("--trace", str(ascent_trace), "--tick", "999999"),
        ("--tick", "3", "--behavior", "ascend"),
        ("--trace", str(tmp_path / "missing.jsonl")),
        (),
    ):
        done = ipd("dot", *args)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, (args, done.stderr)


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed (CI installs it)")
def test_svg_and_png_through_graphviz(ascent_trace, tmp_path):
    svg = tmp_path / "tree.svg"
    done = ipd("dot", "--trace", str(ascent_trace), "--at", "10", "-o", str(svg))
    assert done.returncode == 0, done.stderr
    text = svg.read_text()
    assert "<svg" in text and "Stair counter guard" in text
    png = render(tree_dot(bare_rows("descend", StairParams(7, 11, 3, 0))), "png")
    assert png.startswith(b"\x89PNG")


def test_without_graphviz_svg_says_how_to_install_it(tmp_path):
    env = {**os.environ, "PATH": str(tmp_path)}  # no dot on this PATH
    done = ipd("dot", "--behavior", "ascend", "--format", "svg", env=env)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "apt-get install graphviz" in done.stderr
    assert ipd("dot", "--behavior", "ascend", env=env).returncode == 0  # plain dot needs nothing


def test_live_fetches_the_status_pages_tree():
    body = tree_dot(bare_rows("ascend", StairParams(7, 11, 3, 90))).encode()

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200 if self.path == "/tree.dot" else 404)
            self.end_headers()
            self.wfile.write(body if self.path == "/tree.dot" else b"")

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        done = ipd("dot", "--live", f"127.0.0.1:{server.server_port}")
        assert done.returncode == 0 and done.stdout == body.decode()
    finally:
        server.shutdown()
    gone = ipd("dot", "--live", f"127.0.0.1:{server.server_port}")
    assert gone.returncode == 2 and "cannot fetch" in gone.stderr
