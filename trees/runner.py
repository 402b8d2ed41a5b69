"""``BehaviorRunner``: ticks one behaviour tree on Percepts and merges its command keys into one
``ActuatorCommand`` per tick.

Merge rule (explicit, one place): a guard's ``cmd/stop`` overrides everything (STOP); otherwise
linear X = ``cmd/drive_pct`` (only the protocol's Drive writes it), rotational Z =
``cmd/turn_pct`` (align platform) + ``cmd/skew_turn_pct`` (skew guard), flippers =
``cmd/front_track_pct`` / ``cmd/rear_track_pct``; the sum is clamped to -100..100. Once the tree has
finished (SUCCESS or FAILURE) the runner outputs STOP and ticks it no more.

The tree is py_trees' own ``BehaviourTree`` and every blackboard key goes through a blackboard client
(tools/bench_tree.py measures what that costs: well inside the 50 ms tick; ``_Tree`` says which one
cost of py_trees' tick is left out, and why). ``TreeRecorder`` is the trace's view of the tree
(docs/trace_format.md, version 2), a visitor of that ``BehaviourTree``: its structure once, then per
tick one status character a node and only the feedback and values that changed.
"""

from __future__ import annotations

import math
import operator
import typing

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from ipd.core.frames import STOP, ActuatorCommand
from ipd.core.profile import ANDROS, PlatformProfile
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
    blackboard_client,
)

if typing.TYPE_CHECKING:
    from ipd.core.perception import Percepts

_OPENING_STAGE = 0
STATUS_CHAR = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "-"}
"""One character a node in a trace's status string (docs/trace_format.md)."""
_CHAR_OF = {status._value_: char for status, char in STATUS_CHAR.items()}  # str keys hash in C
_STATUS_VALUE = operator.attrgetter("status._value_")
TRACE_DIGITS = 4
"""Node values in a trace are rounded to this many decimals: 1e-4 deg or in, far below the 8-bit
ADCs' resolution (GP2D12 and DWT through the TLC545, thesis 2.3.1-2.3.2), so nothing real is lost."""
_SCALE = 10.0**TRACE_DIGITS


def walk(root: Behaviour) -> typing.Iterator[tuple[Behaviour, Behaviour | None]]:
    """(node, parent) in tree order (pre-order, children left to right)."""
    stack: list[tuple[Behaviour, Behaviour | None]] = [(root, None)]
    while stack:
        node, parent = stack.pop()
        yield node, parent
        if node.children:
            stack.extend([(c, node) for c in reversed(node.children)])


class _Tree(py_trees.trees.BehaviourTree):
    """py_trees' ``BehaviourTree`` with its tick's one cost that changes nothing left out: after
    ticking, ``BehaviourTree.tick`` walks the whole tree (every node, each tick) to show it to the
    visitors that ask for the full tree; with no such visitor (the trace's ``TreeRecorder`` sees only
    ticked nodes) that walk is skipped. It is the one fast path the trees keep: tools/bench_tree.py
    measured it as about a third of a tree tick, paid on every tick of every campaign run. With a full
    visitor, or pre/post tick handlers, the tick is py_trees' own."""

    def tick(
        self,
        pre_tick_handler: typing.Callable[[py_trees.trees.BehaviourTree], None] | None = None,
        post_tick_handler: typing.Callable[[py_trees.trees.BehaviourTree], None] | None = None,
    ) -> None:
        visitors = self.visitors
        if pre_tick_handler or post_tick_handler or self.pre_tick_handlers or self.post_tick_handlers:
            return super().tick(pre_tick_handler, post_tick_handler)
        if any(v.full for v in visitors):
            return super().tick()
        for visitor in visitors:
            visitor.initialise()
        for node in self.root.tick():
            for visitor in visitors:
                node.visit(visitor)
        for visitor in visitors:
            visitor.finalise()
        self.count += 1
        return None


def set_up(root: Behaviour, namespace: str = "ipd") -> None:
    """py_trees' setup of a tree under ``namespace`` (each node's blackboard client), nothing ticked
    and no blackboard value written: what ``BehaviorRunner`` does first, alone."""
    _Tree(root).setup(namespace=namespace.strip("/") or "ipd")


class BehaviorRunner:
    """One tree (a py_trees ``BehaviourTree``), one namespace of blackboard keys, one command a tick."""

    def __init__(self, root: Behaviour, profile: PlatformProfile = ANDROS, namespace: str = "ipd") -> None:
        self.root = root
        self.profile = profile
        self.namespace = namespace.strip("/") or "ipd"
        self.nodes = list(walk(root))
        if len({n.name for n, _ in self.nodes}) != len(self.nodes):
            names = [n.name for n, _ in self.nodes]
            raise ValueError(f"node names must be unique: {sorted({n for n in names if names.count(n) > 1})}")
        # Per node in tree order, its ``extras`` if it reports values of its own (the snapshot's and
        # the trace's), worked out once: a tree is built and set up inside the tick that starts it.
        self.extras = [_extras_of(n) for n, _ in self.nodes]
        self._rows: list[tuple[Behaviour, dict[str, typing.Any], int | None, typing.Any]] | None = None
        self._stage_nodes = [n for n, _ in self.nodes if stage_of(n) is not None]
        self.bb = blackboard_client(
            f"{self.namespace}/runner", self.namespace, writes=(*COMMAND_KEYS, PERCEPTS, STAIR_PROTOCOL)
        )
        self._clear_commands()
        self.bb.set(STAIR_PROTOCOL, None)
        self.tree = _Tree(root)
        self.tree.setup(namespace=self.namespace)
        self.status: Status = Status.INVALID
        self.stage: int = _OPENING_STAGE
        self.stage_name: str = ""
        self.halted = False
        self.last_command: ActuatorCommand = STOP

    # -- the tick ----------------------------------------------------------------------------------
    def tick(self, percepts: Percepts) -> ActuatorCommand:
        """Tick the tree once on ``percepts`` and return the merged command."""
        if self.finished:
            self.last_command = STOP
            return STOP
        self.bb.set(PERCEPTS, percepts)
        self.tree.tick()
        self.status = self.root.status
        self._track_stage()
        if self.finished:
            self._clear_commands()
            self.last_command = STOP
        else:
            self.last_command = self.merged()
        return self.last_command

    @property
    def ticks(self) -> int:
        """How many times the tree has been ticked."""
        return self.tree.count

    def merged(self) -> ActuatorCommand:
        """The merge rule of the module docstring, on the current blackboard."""
        bb = self.bb  # its keys as attributes, as IPDBehaviour.read does
        if getattr(bb, CMD_STOP):
            return STOP
        return ActuatorCommand(
            linear_x_pct=getattr(bb, CMD_DRIVE),
            rotational_z_pct=getattr(bb, CMD_TURN) + getattr(bb, CMD_SKEW_TURN),
            front_track_pct=getattr(bb, CMD_FRONT),
            rear_track_pct=getattr(bb, CMD_REAR),
        ).clamped()

    def halt(self) -> ActuatorCommand:
        """Stop the tree cleanly: every running node's ``terminate`` zeroes its command; returns STOP."""
        if self.root.status == Status.RUNNING:
            self.root.stop(Status.INVALID)
        if self.status == Status.RUNNING or self.status == Status.INVALID:
            self.status = Status.INVALID
        self.halted = True
        self._clear_commands()
        self.last_command = STOP
        return STOP

    @property
    def finished(self) -> bool:
        return self.halted or self.status in (Status.SUCCESS, Status.FAILURE)

    @property
    def protocol(self) -> int | None:
        return self.bb.get(STAIR_PROTOCOL)

    # -- introspection -----------------------------------------------------------------------------
    def snapshot(self) -> list[dict[str, typing.Any]]:
        """Per node in tree order: id, name, type, parent id, status, feedback, plus node values."""
        if self._rows is None:  # the static part of every row, once per tree
            ids = {id(n): i for i, (n, _) in enumerate(self.nodes)}
            self._rows = [
                (
                    node,
                    {
                        "id": i,
                        "name": node.name,
                        "type": type(node).__name__,
                        "parent": None if parent is None else ids[id(parent)],
                    },
                    stage_of(node),
                    self.extras[i],
                )
                for i, (node, parent) in enumerate(self.nodes)
            ]
        rows = []
        for node, head, stage, extras in self._rows:
            row = {**head, "status": node.status.name, "feedback": node.feedback_message}
            if stage is not None:
                row["stage"] = stage
            if extras is not None:
                row.update(extras())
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
        running = [n for n in self._stage_nodes if n.status == Status.RUNNING]
        if running:
            self.stage = running[-1].stage_number
            self.stage_name = running[-1].stage_name
            return
        if self.stage == _OPENING_STAGE:
            tip = self.root.tip()
            if tip is not None and tip.status == Status.RUNNING:
                self.stage_name = tip.name


def stage_of(node: Behaviour) -> int | None:
    """A protocol stage's number (builders.Stage), None for any other node."""
    return getattr(node, "stage_number", None)


def _extras_of(node: Behaviour) -> typing.Callable[[], dict[str, typing.Any]] | None:
    """``node.extras`` if the node reports values of its own (the base class reports none)."""
    if isinstance(node, IPDBehaviour) and type(node).extras is not IPDBehaviour.extras:
        return node.extras
    return None


def _rounded(value: typing.Any) -> typing.Any:
    """A node value as a trace holds it: floats to ``TRACE_DIGITS`` (non-finite as None), tuples as lists."""
    if type(value) is float:
        return round(value * _SCALE) / _SCALE if math.isfinite(value) else None
    if isinstance(value, tuple):
        return [_rounded(v) for v in value]
    return value


_ABSENT = object()


class TreeRecorder(py_trees.visitors.VisitorBase):
    """What a trace records of one runner's tree (docs/trace_format.md, version 2).

    ``structure`` (once per tree): ``[id, name, type, parent id, stage number]`` per node in tree order.
    Per tick, ``observe()`` gives the statuses, one ``STATUS_CHAR`` a node, and ``[id, {key: value}]``
    for each node whose feedback (key ``feedback``) or values changed since the previous call, only
    the keys that changed (the first call reports every node's values, and its feedback unless empty).

    A visitor of the runner's ``BehaviourTree`` (a logger as an observer, as BehaviorTree.CPP's are),
    so recording costs the tick little: a node's feedback and values change only in its own
    ``initialise``/``update`` (it was ticked: py_trees shows this visitor every node it ticks) or
    ``terminate`` (its status changed); only those nodes are looked at.
    """

    def __init__(self, runner: BehaviorRunner) -> None:
        super().__init__(full=False)
        tree = runner.tree
        nodes = runner.nodes
        self._nodes = [node for node, _ in nodes]
        self._index = {id(node): i for i, node in enumerate(self._nodes)}
        index = self._index
        self.structure: list[list[typing.Any]] = [
            [i, node.name, type(node).__name__, None if parent is None else index[id(parent)], stage_of(node)]
            for i, (node, parent) in enumerate(nodes)
        ]
        self.announced = False  # the structure has been given to a trace
        # Per node: [node, extras, last raw feedback, last raw values, last recorded values].
        self._watch: list[list[typing.Any]] = [
            [node, extras, _ABSENT, _ABSENT, {"feedback": ""}]
            for node, extras in zip(self._nodes, runner.extras, strict=True)
        ]
        self._ticked: set[int] = set()  # nodes ticked since the last observe()
        self._first = True
        self._statuses = ""
        tree.add_visitor(self)

    def run(self, behaviour: Behaviour) -> None:
        """py_trees calls this for every node it ticks."""
        self._ticked.add(self._index[id(behaviour)])

    def statuses(self) -> str:
        return "".join(map(_CHAR_OF.__getitem__, map(_STATUS_VALUE, self._nodes)))

    def observe(self) -> tuple[str, list[list[typing.Any]]]:
        """(statuses, changes) as of now; see the class docstring."""
        statuses = self.statuses()
        if self._first:
            candidates: typing.Iterable[int] = range(len(self._watch))
        else:
            touched = self._ticked
            if statuses != self._statuses:
                touched.update(
                    i for i, (a, b) in enumerate(zip(statuses, self._statuses, strict=True)) if a != b
                )
            candidates = sorted(touched)
        self._first, self._ticked, self._statuses = False, set(), statuses
        return statuses, self._changes(candidates)

    def _changes(self, candidates: typing.Iterable[int]) -> list[list[typing.Any]]:
        out: list[list[typing.Any]] = []
        watch = self._watch
        for i in candidates:
            w = watch[i]
            node, extras, feedback, values, recorded = w
            fb = node.feedback_message
            now = extras() if extras is not None else None
            if fb == feedback and now == values:
                continue
            w[2], w[3] = fb, now
            changed: dict[str, typing.Any] = {}
            if recorded.get("feedback", _ABSENT) != fb:
                changed["feedback"] = recorded["feedback"] = fb
            if now:
                for key, value in now.items():
                    value = _rounded(value)
                    if recorded.get(key, _ABSENT) != value:
                        changed[key] = recorded[key] = value
            if changed:
                out.append([i, changed])
        return out
