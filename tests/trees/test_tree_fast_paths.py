"""The tick's fast paths change nothing: whole behaviours through the Controller, recorded with
``IPDBehaviour``'s own ``tick`` and direct blackboard access, and again through py_trees' own
``Behaviour.tick`` and blackboard clients (an activity stream on forces every access through them),
give the very same trace, byte for byte."""

from __future__ import annotations

import py_trees
import pytest

from ipd.core.stair_geometry import StairParams
from ipd.service.recording import run_recorded
from ipd.trees.base import IPDBehaviour


def _trace(tmp_path, direction: str, name: str) -> bytes:
    path = tmp_path / f"{name}.jsonl"
    summary = run_recorded(direction, StairParams(7, 11, 3, 90.0), path, seed=3)
    assert summary["result"] == "SUCCESS"
    return path.read_bytes()


@pytest.mark.parametrize("direction", ["ascend", "descend"])
def test_fast_tick_and_blackboard_give_the_same_trace(tmp_path, direction):
    fast = _trace(tmp_path, direction, "fast")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(IPDBehaviour, "tick", py_trees.behaviour.Behaviour.tick)
        py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=10)
        try:
            slow = _trace(tmp_path, direction, "slow")
            assert py_trees.blackboard.Blackboard.activity_stream is not None  # it was on throughout
        finally:
            py_trees.blackboard.Blackboard.disable_activity_stream()
    assert fast == slow
