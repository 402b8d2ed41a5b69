"""Tree structure (which guards run beside which protocol), the arbiter, and the runner's merge."""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import ParallelPolicy, Status
from tree_helpers import make_percepts

from ipd.core.frames import ActuatorCommand
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.trees.builders import Stage, ascend_tree, aux_actuator_tree, descend_tree
from ipd.trees.decorators import Timeout
from ipd.trees.runner import BehaviorRunner, walk

SHORT = StairParams(7.0, 11.0, 3, 0.0)
LONG = StairParams(7.0, 11.0, 12, 0.0)


def bare(node):
    """The node a ``Timeout`` bounds (the node itself if it has none)."""
    return node.decorated if isinstance(node, Timeout) else node


def names(node):
    return [bare(c).name for c in node.children]


@pytest.mark.parametrize("build", [ascend_tree, descend_tree])
def test_opening_sequence_then_guards_beside_the_arbiter(build):
    root = build(LONG)
    assert isinstance(root, py_trees.composites.Sequence)
    assert names(root) == ["Compute stair geometry", "Align platform", "Stair task"]
    task = root.children[2]
    assert isinstance(task, py_trees.composites.Parallel)
    guards = ["Skew alignment guard", "Stair counter guard", "Evidence guard"]
    assert names(task) == [*guards, "Protocol arbiter"]
    # the parallel ends with the protocol: its policy waits on the arbiter only
    assert isinstance(task.policy, ParallelPolicy.SuccessOnSelected)
    assert task.policy.children == [task.children[3]]
    arbiter = task.children[3]
    assert isinstance(arbiter, py_trees.composites.Selector)
    assert len(arbiter.children) == 2


def stages(protocol):
    return [(c.stage_number, c.name) for c in protocol.children if isinstance(c, Stage)]


def test_ascend_protocol_stages_and_their_triggers():
    arbiter = ascend_tree(LONG).children[2].children[3]
    p1, p2 = arbiter.children
    assert [n for n, _ in stages(p1)] == [1, 2, 3, 4, 5, 6]
    assert [n for n, _ in stages(p2)] == [1, 2, 3, 4, 5, 6, 7]
    s = {n: node for n, node in ((c.stage_number, c) for c in p2.children if isinstance(c, Stage))}
    assert {bare(c).track for c in s[1].children} == {"front", "rear"}
    two_steps, on_line = s[2].policy.children[0].children  # after two steps, with the body on the line
    assert bare(two_steps).count == 2
    assert [type(bare(c)).__name__ for c in on_line.children] == ["BodyOnStairLine", "WaitForSteps"]
    assert bare(s[3].policy.children[0]).from_end == 0  # until the last step
    flippers = {n: [bare(c).target for c in s[n].children if hasattr(bare(c), "track")] for n in (3, 4, 5)}
    assert flippers == {3: ["parallel_with_stair_line"], 4: ["down_to_catch"], 5: ["parallel_to_ground"]}
    assert type(bare(s[5].policy.children[-1])).__name__ == "WaitForLevel"  # level on the landing


def test_descend_protocol_2_waits_for_the_third_to_last_step():
    arbiter = descend_tree(LONG).children[2].children[3]
    p2 = arbiter.children[1]
    s = {c.stage_number: c for c in p2.children if isinstance(c, Stage)}
    assert type(bare(s[1].policy.children[0])).__name__ == "LandingEdgeAhead"
    until = s[4].policy.children[-1]  # the third to last step; if the count lags, the front tracks
    assert bare(until.children[0]).from_end == 2  # meeting the floor, or at the latest the floor itself
    assert [type(bare(c)).__name__ for c in until.children[1:]] == ["WaitForNoseRising", "WaitForLevel"]
    assert {bare(c).target for c in s[2].children} == {"down_to_catch", "rear_down_to_rotate"}


@pytest.mark.parametrize("build", [ascend_tree, descend_tree])
def test_node_names_are_unique(build):
    all_names = [n.name for n, _ in walk(build(LONG))]
    assert len(all_names) == len(set(all_names))


def crit_flight(delta_steps: int) -> StairParams:
    step = StairParams(7.0, 11.0, 1).step_length_in
    n = int(ANDROS.critical_length_in // step) + delta_steps
    return StairParams(7.0, 11.0, n, 0.0)


@pytest.mark.parametrize(
    ("params", "protocol"),
    [
        (crit_flight(0), 1),  # below the critical length
        (crit_flight(1), 2),  # above
        (StairParams(12.0, 16.0, 3, 0.0), 1),  # exactly at it: 3 x 20 in = 60 in
    ],
)
def test_arbiter_at_below_and_above_the_critical_length(params, protocol):
    runner = BehaviorRunner(ascend_tree(params), namespace="arb")
    # heading aligned and the front track already at beta: the tree reaches the arbiter in one tick
    p = make_percepts(track_front_deg=params.pitch_deg, track_rear_deg=0.0)
    runner.tick(p)
    runner.tick(make_percepts(t=0.05, track_front_deg=params.pitch_deg, track_rear_deg=0.0))
    assert runner.protocol == protocol
    chosen = runner.node(f"A{protocol} protocol {protocol}?")
    other = runner.node(f"A{3 - protocol} protocol {3 - protocol}?")
    assert chosen.status is Status.SUCCESS
    assert other.status in (Status.FAILURE, Status.INVALID)
    assert runner.stage >= 1


def test_runner_merges_drive_turn_and_skew_and_a_stop_overrides():
    runner = BehaviorRunner(aux_actuator_tree(None, None), namespace="merge")
    runner.bb.set("cmd/drive_pct", 40.0)
    runner.bb.set("cmd/turn_pct", 90.0)
    runner.bb.set("cmd/skew_turn_pct", 25.0)
    runner.bb.set("cmd/front_track_pct", -100.0)
    assert runner.merged() == ActuatorCommand(40.0, 100.0, -100.0, 0.0)  # clamped sum
    runner.bb.set("cmd/stop", True)
    assert runner.merged().is_stop


def test_aux_actuator_tree_moves_both_tracks_then_stops():
    runner = BehaviorRunner(aux_actuator_tree(20.0, -10.0, controller="thesis"), namespace="aux")
    cmd = runner.tick(make_percepts(track_front_deg=0.0, track_rear_deg=0.0))
    assert cmd.front_track_pct > 0 and cmd.rear_track_pct < 0
    assert cmd.linear_x_pct == 0 and cmd.rotational_z_pct == 0
    cmd = runner.tick(make_percepts(t=0.05, track_front_deg=20.2, track_rear_deg=0.0))
    assert cmd.front_track_pct == 0 and cmd.rear_track_pct < 0
    assert runner.status is Status.RUNNING
    cmd = runner.tick(make_percepts(t=0.1, track_front_deg=23.0, track_rear_deg=-10.5))
    assert runner.status is Status.SUCCESS and cmd.is_stop  # the front is not re-ticked once there
    assert runner.tick(make_percepts(t=0.15)).is_stop  # a finished tree stays stopped


def test_halt_terminates_running_nodes_and_returns_stop():
    runner = BehaviorRunner(aux_actuator_tree(60.0, None), namespace="halt")
    assert not runner.tick(make_percepts()).is_stop
    assert runner.halt().is_stop
    assert runner.bb.get("cmd/front_track_pct") == 0.0
    assert runner.node("Aux 5: front track").status is Status.INVALID
    assert runner.tick(make_percepts(t=0.05)).is_stop


def test_snapshot_lists_every_node_in_tree_order_with_parents():
    runner = BehaviorRunner(ascend_tree(LONG), namespace="snap")
    runner.tick(make_percepts(heading_deg=40.0))
    rows = runner.snapshot()
    assert rows[0]["name"] == "Set Behavior 1: ascend" and rows[0]["parent"] is None
    assert [r["id"] for r in rows] == list(range(len(rows)))
    by_name = {r["name"]: r for r in rows}
    assert by_name["Align platform"]["status"] == "RUNNING"
    assert by_name["Align platform within 60 s"]["parent"] == 0
    assert by_name["Align platform"]["parent"] == by_name["Align platform within 60 s"]["id"]
    assert by_name["Align platform"]["error_deg"] == pytest.approx(-40.0)
    assert "max_skew_deg" in by_name["Skew alignment guard"]
    assert {"id", "name", "type", "parent", "status", "feedback"} <= set(rows[5])


def test_two_runners_coexist_in_one_process():
    a = BehaviorRunner(aux_actuator_tree(30.0, None), namespace="one")
    b = BehaviorRunner(aux_actuator_tree(-30.0, None), namespace="two")
    ca = a.tick(make_percepts())
    cb = b.tick(make_percepts())
    assert ca.front_track_pct > 0 > cb.front_track_pct


def test_unknown_controller_is_refused():
    with pytest.raises(ValueError):
        ascend_tree(LONG, controller="pid")


def test_a_tree_built_again_reuses_the_blackboard_clients_of_the_last():
    """Every Set Behavior builds a fresh tree: its nodes get the clients (and key registrations) of
    the last tree of the same names, so py_trees' blackboard does not grow a tree's worth each start."""
    board = py_trees.blackboard.Blackboard
    BehaviorRunner(ascend_tree(LONG), namespace="again")
    clients = set(board.clients)
    access = {key: (set(m.read), set(m.write)) for key, m in board.metadata.items()}
    for _ in range(3):
        runner = BehaviorRunner(ascend_tree(LONG), namespace="again")
    assert set(board.clients) == clients
    assert {key: (set(m.read), set(m.write)) for key, m in board.metadata.items()} == access
    assert not runner.tick(make_percepts(heading_deg=40.0)).is_stop  # the new tree reads and writes
    assert runner.node("Align platform").status is Status.RUNNING


def test_a_cleared_blackboard_gets_new_clients():
    BehaviorRunner(aux_actuator_tree(30.0, None), namespace="cleared")
    py_trees.blackboard.Blackboard.clear()
    runner = BehaviorRunner(aux_actuator_tree(30.0, None), namespace="cleared")
    assert runner.bb.id() in py_trees.blackboard.Blackboard.clients
    assert runner.tick(make_percepts(track_front_deg=0.0)).front_track_pct > 0
