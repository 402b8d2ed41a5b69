"""Why a tree failed: the node whose failure made the root fail, read from snapshot rows.

A failure propagates up: a Sequence or Parallel fails with its failed child, a decorator with its
child (or on its own, a Timeout), a Selector when every child has failed. At a Selector the children
that fail on their first node were not applicable (the protocol arbiter's ``IsProtocol`` says "not
this protocol"): they are the Selector trying its options, not the cause. So the cause is found by
walking down from the root along failed children, at a Selector into the last option that was
actually tried. Both the supervisor's outcome and the closed loop's summary name this node.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

Row = Mapping[str, Any]


def _failed(row: Row) -> bool:
    return str(row.get("status")) in ("FAILURE", "Status.FAILURE")


def failure_cause(rows: Sequence[Row]) -> Row | None:
    """The failed node that explains the root's failure (``None`` if the root did not fail)."""
    children: dict[Any, list[Row]] = {}
    for row in rows:
        children.setdefault(row.get("parent"), []).append(row)
    roots = children.get(None, [])
    if not roots or not _failed(roots[0]):
        return None
    node = roots[0]
    while True:
        failed = [c for c in children.get(node["id"], ()) if _failed(c)]
        if not failed:
            return node
        if node.get("type") == "Selector":
            tried = [c for c in failed if not _not_applicable(c, children)]
            node = (tried or failed)[-1]
        else:
            node = failed[0]


def _not_applicable(row: Row, children: Mapping[Any, list[Row]]) -> bool:
    kids = children.get(row["id"], ())
    return bool(kids) and _failed(kids[0])
