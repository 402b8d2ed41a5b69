"""Shared fixtures. Every test starts with an empty py_trees blackboard."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _clear_blackboard():
    try:
        import py_trees
    except ImportError:  # pragma: no cover
        yield
        return
    py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=1)
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
