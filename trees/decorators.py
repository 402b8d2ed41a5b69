"""Decorators of IPD behaviours (py_trees style: a node with one child that changes its status).

``Timeout`` is py_trees' ``decorators.Timeout`` on the controller's clock: the time of the tick's
Percepts, not the wall clock, so a simulated or replayed run times out on the same tick as the robot
would (ARCHITECTURE.md: time comes in as an argument).
"""

from __future__ import annotations

import typing

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from ipd.trees.base import DEFAULT_NAMESPACE, PERCEPTS, blackboard_client


class Timeout(py_trees.decorators.Decorator):
    """FAILURE, with the child stopped, once the child has run for more than ``duration_s`` (seconds
    of Percepts time since the first tick of this run); otherwise the child's own status. The
    feedback says what the child was doing when time ran out."""

    def __init__(self, child: Behaviour, duration_s: float, name: str | None = None) -> None:
        super().__init__(name=name or f"{child.name} within {duration_s:.0f} s", child=child)
        self.duration_s = duration_s
        self.t0: float | None = None
        self.bb: py_trees.blackboard.Client | None = None

    def setup(self, **kwargs: typing.Any) -> None:
        namespace = str(kwargs.get("namespace", DEFAULT_NAMESPACE))
        self.bb = blackboard_client(self.name, namespace, reads=(PERCEPTS,))
        self.blackboards = [self.bb]

    def initialise(self) -> None:
        self.t0 = None
        self.feedback_message = ""

    def update(self) -> Status:
        status = self.decorated.status
        if status is not Status.RUNNING:
            return status
        if self.bb is None:
            self.setup()
        assert self.bb is not None
        try:
            t = getattr(self.bb, PERCEPTS).t  # the key as the client's attribute (IPDBehaviour.read)
        except (KeyError, AttributeError):  # no Percepts yet: no clock to time out on
            return status
        self.t0 = t if self.t0 is None else self.t0
        if t - self.t0 <= self.duration_s:
            return status
        doing = self.decorated.feedback_message
        self.feedback_message = f"{self.decorated.name}: timed out after {self.duration_s:.0f} s" + (
            f" ({doing})" if doing else ""
        )
        self.decorated.stop(Status.INVALID)
        return Status.FAILURE
