"""``BehaviorRunner``: ticks one behaviour tree on Percepts and merges its command keys into one
``ActuatorCommand`` per tick.

Merge rule (explicit, one place): a guard's ``cmd/stop`` overrides everything (STOP); otherwise
linear X = ``cmd/drive_pct`` (only the protocol's Drive writes it), rotational Z =
``cmd/turn_pct`` (align platform) + ``cmd/skew_turn_pct`` (skew guard), flippers =
``cmd/front_track_pct`` / ``cmd/rear_track_pct``; the sum is clamped to -100..100. Once the tree has
finished (SUCCESS or FAILURE) the runner outputs STOP and ticks it no more.
"""

from __future__ import annotations

import typing

import py_trees
from ipd.trees.base import (
    CMD_DRIVE,
    CMD_FRONT,
    CMD_REAR,
    CMD_SKEW_TURN,
    CMD_STOP,
    CMD_TURN,
    COMMAND_KEYS,
    PERCEPTS,
    STAIR_PROTOCOL,
    IPDBehaviour,
)
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from ipd.frames import STOP, ActuatorCommand
from ipd.profile import ANDROS, PlatformProfile

if typing.TYPE_CHECKING:
    from ipd.perception import Percepts

_OPENING_STAGE = 0


def walk(root: Behaviour) -> typing.Iterator[tuple[Behaviour, Behaviour | None]]:
    """(node, parent) in tree order (pre-order, children left to right)."""
    stack: list[tuple[Behaviour, Behaviour | None]] = [(root, None)]
    while stack:
        node, parent = stack.pop()
        yield node, parent
        stack.extend((c, node) for c in reversed(node.children))


class BehaviorRunner:
    """One tree, one namespace of blackboard keys, one command a tick."""

    def __init__(self, root: Behaviour, profile: PlatformProfile = ANDROS, namespace: str = "ipd") -> None:
        self.root = root
        self.profile = profile
        self.namespace = namespace.strip("/") or "ipd"
        names = [n.name for n, _ in walk(root)]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"node names must be unique: {dupes}")
        self.nodes = list(walk(root))
        self._ids = {id(n): i for i, (n, _) in enumerate(self.nodes)}
        self.bb = py_trees.blackboard.Client(name=f"{self.namespace}/runner", namespace=self.namespace)
        for key in (*COMMAND_KEYS, PERCEPTS, STAIR_PROTOCOL):
            self.bb.register_key(key=key, access=py_trees.common.Access.WRITE)
        self._clear_commands()
        self.bb.set(STAIR_PROTOCOL, None)
        py_trees.trees.setup(root, namespace=self.namespace)
        self.status: Status = Status.INVALID
        self.stage: int = _OPENING_STAGE
        self.stage_name: str = ""
        self.ticks = 0
        self.last_command: ActuatorCommand = STOP

    # -- the tick ----------------------------------------------------------------------------------
    def tick(self, percepts: Percepts) -> ActuatorCommand:
        """Tick the tree once on ``percepts`` and return the merged command."""
        if self.finished:
            self.last_command = STOP
            return STOP
        self.bb.set(PERCEPTS, percepts)
        self.root.tick_once()
        self.ticks += 1
        self.status = self.root.status
        self._track_stage()
        if self.finished:
            self._clear_commands()
            self.last_command = STOP
        else:
            self.last_command = self.merged()
        return self.last_command

    def merged(self) -> ActuatorCommand:
        """The merge rule of the module docstring, on the current blackboard."""
        g = self.bb.get
        if g(CMD_STOP):
            return STOP
        return ActuatorCommand(
            linear_x_pct=g(CMD_DRIVE),
            rotational_z_pct=g(CMD_TURN) + g(CMD_SKEW_TURN),
            front_track_pct=g(CMD_FRONT),
            rear_track_pct=g(CMD_REAR),
        ).clamped()

    def halt(self) -> ActuatorCommand:
        """Stop the tree cleanly: every running node's ``terminate`` zeroes its command; returns STOP."""
        if self.root.status == Status.RUNNING:
            self.root.stop(Status.INVALID)
        if self.status == Status.RUNNING or self.status == Status.INVALID:
            self.status = Status.INVALID
        self._halted = True
        self._clear_commands()
        self.last_command = STOP
        return STOP

    @property
    def finished(self) -> bool:
        return self.status in (Status.SUCCESS, Status.FAILURE) or getattr(self, "_halted", False)

    @property
    def protocol(self) -> int | None:
        return self.bb.get(STAIR_PROTOCOL)

    # -- introspection -----------------------------------------------------------------------------
    def snapshot(self) -> list[dict[str, typing.Any]]:
        """Per node in tree order: id, name, type, parent id, status, feedback, plus node values."""
        rows = []
        for i, (node, parent) in enumerate(self.nodes):
            row: dict[str, typing.Any] = {
                "id": i,
                "name": node.name,
                "type": type(node).__name__,
                "parent": None if parent is None else self._ids[id(parent)],
                "status": node.status.name,
                "feedback": node.feedback_message,
            }
            stage = getattr(node, "stage_number", None)
            if stage is not None:
                row["stage"] = stage
            if isinstance(node, IPDBehaviour):
                row.update(node.extras())
            rows.append(row)
        return rows

    def node(self, name: str) -> Behaviour:
        for n, _ in self.nodes:
            if n.name == name:
                return n
        raise KeyError(name)

    # -- internals ---------------------------------------------------------------------------------
    def _clear_commands(self) -> None:
        for key in COMMAND_KEYS:
            self.bb.set(key, False if key == CMD_STOP else 0.0)

    def _track_stage(self) -> None:
        running = [
            n
            for n, _ in self.nodes
            if n.status == Status.RUNNING and getattr(n, "stage_number", None) is not None
        ]
        if running:
            self.stage = running[-1].stage_number
            self.stage_name = running[-1].stage_name
            return
        if self.stage == _OPENING_STAGE:
            tip = self.root.tip()
            if tip is not None and tip.status == Status.RUNNING:
                self.stage_name = tip.name
