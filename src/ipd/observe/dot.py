"""A behaviour tree with each node's status as Graphviz dot (``ipd dot``).

py_trees draws structure, not status; here each node of a tree snapshot (``BehaviorRunner.snapshot()``,
or a trace's tick folded back into the same rows by ``ipd.observe.replay.Trace.tree_rows``) is a box filled by
its status (success, failure, running, not visited),
labelled with its name, type, feedback message and its own values: the guards' skew error and the
stair counter's steps, a flipper's target and angle, a drive's distance (``extras()`` of each node).
Plain dot needs nothing installed; svg and png go through Graphviz's ``dot`` program.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Sequence
from typing import Any

from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.trees.builders import tree_for
from ipd.trees.runner import BehaviorRunner

STATUS_FILL = {
    "SUCCESS": "#9be39b",  # green
    "FAILURE": "#f28b82",  # red
    "RUNNING": "#ffe27a",  # amber
    "INVALID": "#eeeeee",  # not visited (or reset): grey
}
STATUS_TEXT = {"SUCCESS": "success", "FAILURE": "failure", "RUNNING": "running", "INVALID": "not visited"}
# py_trees' own glyphs for composites, so the drawing reads like py_trees.display's.
_GLYPH = {"Sequence": "\u2192", "Selector": "?", "Parallel": "\u21c9", "Stage": "\u21c9"}
_BASE_KEYS = frozenset({"id", "name", "type", "parent", "status", "feedback", "stage"})
FORMATS = ("dot", "svg", "png")
INSTALL_HINT = "install Graphviz (apt-get install graphviz)"


class GraphvizMissing(RuntimeError):
    """Graphviz's ``dot`` program is not on PATH."""


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.2f}".rstrip("0").rstrip(".") if v == v else "nan"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return str(v)


def node_label(row: dict[str, Any]) -> str:
    """Name (with its composite glyph), type and status, then feedback and the node's values."""
    glyph = _GLYPH.get(row.get("type", ""), "")
    status = str(row.get("status") or "INVALID")
    lines = [
        f"{glyph} {row['name']}".strip(),
        f"{row.get('type', '')} \u00b7 {STATUS_TEXT.get(status, status.lower())}",
    ]
    if row.get("stage") is not None:
        lines[1] += f" \u00b7 stage {row['stage']}"
    feedback = str(row.get("feedback") or "")
    if feedback:
        lines.append(feedback if len(feedback) <= 60 else feedback[:57] + "...")
    extras = [f"{k} = {_value(v)}" for k, v in row.items() if k not in _BASE_KEYS and v is not None]
    lines.extend(extras)
    return "\n".join(lines)


def tree_dot(
    rows: Sequence[dict[str, Any]],
    *,
    title: str | None = None,
    name: str = "ipd_tree",
) -> str:
    """The dot text of a tree snapshot (rows in tree order, ``parent`` the parent's ``id``)."""
    out = [
        f"digraph {name} {{",
        "  graph [rankdir=TB, nodesep=0.25, ranksep=0.4, fontname=Helvetica, fontsize=12"
        + (f", labelloc=t, label={_quote(title)}" if title else "")
        + "];",
        '  node [shape=box, style="rounded,filled", fontname=Helvetica, fontsize=10, penwidth=1];',
        "  edge [arrowhead=none, color=gray40];",
    ]
    if not rows:
        out.append('  empty [label="no tree running", style=dashed];')
    for row in rows:
        status = str(row.get("status") or "INVALID")
        fill = STATUS_FILL.get(status, STATUS_FILL["INVALID"])
        composite = row.get("type") in _GLYPH
        attrs = [f"label={_quote(node_label(row))}", f'fillcolor="{fill}"']
        if composite:
            attrs.append('style="filled"')
        if status == "RUNNING":
            attrs.append("penwidth=2")
        out.append(f"  n{int(row['id'])} [{', '.join(attrs)}];")
    for row in rows:
        if row.get("parent") is not None:
            out.append(f"  n{int(row['parent'])} -> n{int(row['id'])};")
    out.append("}")
    return "\n".join(out) + "\n"


def legend_title(line: dict[str, Any]) -> str:
    """A title for a trace tick: time, state, behaviour, stage and steps counted."""
    percepts = line.get("percepts") or {}
    parts = [f"t = {float(line.get('t', 0.0)):.2f} s (tick {line.get('tick')})", str(line.get("state", ""))]
    if line.get("stage_name"):
        parts.append(f"stage {line.get('stage')}: {line['stage_name']}")
    if percepts.get("step_count") is not None and line.get("behaviour"):
        parts.append(f"steps counted {percepts['step_count']}")
    return "  |  ".join(p for p in parts if p)


def bare_rows(
    behavior: str, params: StairParams, profile: PlatformProfile | None = None, controller: str = "predictive"
) -> list[dict[str, Any]]:
    """The snapshot of a freshly built tree (every node not visited): its bare structure."""
    profile = profile or ANDROS
    runner = BehaviorRunner(tree_for(behavior, params, profile, controller), profile, namespace="dot")
    return runner.snapshot()


def render(dot_text: str, fmt: str) -> bytes:
    """``dot_text`` as ``fmt`` bytes ("dot" needs nothing; "svg"/"png" run Graphviz's ``dot``)."""
    if fmt == "dot":
        return dot_text.encode("utf-8")
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}")
    exe = shutil.which("dot")
    if exe is None:
        raise GraphvizMissing(f"{fmt} needs Graphviz's 'dot' program, which is not on PATH: {INSTALL_HINT}")
    done = subprocess.run([exe, f"-T{fmt}"], input=dot_text.encode("utf-8"), capture_output=True, timeout=60)
    if done.returncode != 0:
        first = (done.stderr.decode("utf-8", "replace").strip().splitlines() or ["failed"])[0]
        raise RuntimeError(f"Graphviz dot: {first}")
    return done.stdout
