"""Scripted blackboards and Percepts for the behaviour-tree unit tests."""

from __future__ import annotations

import typing

import py_trees
import pytest
from tree_helpers import make_percepts


class Board:
    """A blackboard namespace a test writes to directly, and ticks single nodes on."""

    def __init__(self, namespace: str = "test") -> None:
        self.namespace = namespace
        self.client = py_trees.blackboard.Client(name="test-board", namespace=namespace)

    def set(self, key: str, value: typing.Any) -> None:
        if key not in self.client.write:
            self.client.register_key(key=key, access=py_trees.common.Access.WRITE)
        self.client.set(key, value)

    def get(self, key: str, default: typing.Any = None) -> typing.Any:
        if key not in self.client.write:
            self.client.register_key(key=key, access=py_trees.common.Access.WRITE)
        try:
            return self.client.get(key)
        except KeyError:
            return default

    def bind(self, node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
        py_trees.trees.setup(node, namespace=self.namespace)
        return node

    def tick(self, node: py_trees.behaviour.Behaviour, **percepts: typing.Any) -> py_trees.common.Status:
        self.set("percepts", make_percepts(**percepts))
        node.tick_once()
        return node.status


@pytest.fixture
def board() -> Board:
    b = Board()
    b.set("stair/heading_deg", 0.0)
    b.set("stair/pitch_deg", 30.0)
    b.set("stair/steps", 12)
    b.set("counter/steps", 0)
    for key in (
        "cmd/drive_pct",
        "cmd/turn_pct",
        "cmd/skew_turn_pct",
        "cmd/front_track_pct",
        "cmd/rear_track_pct",
    ):
        b.set(key, 0.0)
    b.set("cmd/stop", False)
    return b
