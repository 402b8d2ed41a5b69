"""The behaviour table is the one home of a behaviour: the lifecycle, the status code, the reports,
the OCU's names and subscriptions all come from it; and the endpoint's tables take a new message
with one registration."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.ocu.client import SUBSCRIBABLE
from ipd.ocu.console import RUNNING_NAMES
from ipd.service.behaviours import BEHAVIOURS, BY_BEHAVIOR, set_aux_message, set_behavior_message
from ipd.service.controller import REPORTS, Controller, Inbound
from ipd.service.lifecycle import Lifecycle

OCU = jc.Address(2, 1, 40, 1)
IPD = jc.Address(1, 1, 99, 1)


class Bench:
    def __init__(self) -> None:
        self.robot = SimulatedRobot(StairParams(7, 11, 3, 0.0), "ascend", ANDROS, seed=1)
        self.c = Controller()
        self.k = 0

    def tick(self, *messages: jc.Message, ack: int = 1):
        t = self.k * 0.05
        inbox = [
            Inbound(t, jc.encode(m, destination=IPD, source=OCU, ack_nak=ack), "p:1", "raw") for m in messages
        ]
        result = self.c.step(t, self.robot.read(t), inbox)
        self.robot.write(result.command, t)
        self.k += 1
        return [jc.decode(o.data) for o in result.outbox]


def _trigger(kind) -> jc.Message:
    if kind.behavior is None:
        return set_aux_message(30.0, None)
    return set_behavior_message(kind.behavior, StairParams(7, 11, 3, 0.0))


@pytest.mark.parametrize("kind", BEHAVIOURS, ids=lambda b: b.kind)
def test_each_kind_has_its_lifecycle_state(kind):
    lc = Lifecycle()
    lc.fire("initialized")
    assert lc.fire(kind.execute) and lc.state == f"Ready_Executing_{kind.kind}" and lc.running == kind.kind
    assert lc.fire("complete") and lc.idle


@pytest.mark.parametrize("kind", BEHAVIOURS, ids=lambda b: b.kind)
def test_each_kind_is_started_by_its_message_and_reported_by_its_codes(kind):
    b = Bench()
    b.tick()
    b.tick(jc.RequestComponentControl(authority_code=6), ack=0)
    b.tick(_trigger(kind))
    assert b.c.running.kind == kind.kind and b.c.state == f"Ready_Executing_{kind.kind}"
    (_, status), *_ = b.tick(jc.QueryComponentStatus(), ack=0)
    assert status.secondary_status_code == kind.running_code
    assert RUNNING_NAMES[kind.running_code].startswith(kind.name)
    assert (99, kind.report_code) in REPORTS and SUBSCRIBABLE[kind.subscription] == (99, kind.report_code)
    query = (
        jc.QueryAuxiliaryActuators() if kind.behavior is None else jc.QueryBehavior(behavior=kind.behavior)
    )
    ((header, report),) = b.tick(query, ack=0)
    assert isinstance(report, kind.report) and header.command_code == kind.report_code
    assert report.presence_vector  # it runs (aux: the commanded angle; a behaviour: its parameters)


def test_set_behavior_numbers_come_from_the_table():
    b = Bench()
    b.tick()
    b.tick(jc.RequestComponentControl(authority_code=6), ack=0)
    b.tick(set_behavior_message(3, StairParams(7, 11, 3, 0.0)))
    reason = b.c.last_refusal["reason"]
    assert all(f"{n} = {kind.name}" in reason for n, kind in BY_BEHAVIOR.items())


def test_set_behavior_message_refuses_what_the_wire_cannot_carry():
    with pytest.raises(ValueError, match="whole inches"):
        set_behavior_message(1, StairParams(7.5, 11, 3, 0.0))
    message = set_behavior_message(2, StairParams(7, 11, 3, 45.0))
    assert (message.parameter_1, message.parameter_2, message.parameter_3, message.parameter_5) == (
        7,
        11,
        3,
        45.0,
    )
    aux = set_aux_message(None, -10.0)
    assert aux.aux_actuator_5 is None and aux.aux_actuator_6 == pytest.approx(math.radians(-10.0))


def test_a_handler_is_one_registration():
    """A command with no handler is refused; one registration for its message class routes it to
    the new handler (how discovery messages are added); a query handler likewise."""
    b = Bench()
    b.tick()
    b.tick(jc.RequestComponentControl(authority_code=6), ack=0)
    ((header, _),) = b.tick(jc.ConfirmComponentControl(response_code=0))
    assert header.ack_nak == 2 and b.c.last_refusal["reason"] == "not a command this component accepts"
    seen = []
    b.c.endpoint.on_command(jc.ConfirmComponentControl, lambda request: seen.append(request.component))
    ((header, _),) = b.tick(jc.ConfirmComponentControl(response_code=0))
    assert header.ack_nak == 3 and seen == [99]
    b.c.endpoint.on_query(
        jc.QueryComponentAuthority, lambda request: jc.ReportComponentAuthority(authority_code=9)
    )
    ((_, report),) = b.tick(jc.QueryComponentAuthority(), ack=0)
    assert report.authority_code == 9


def test_an_ocu_reads_the_table_without_loading_the_trees():
    """The table names its builders by reference: ``ipd send`` and the console import it (and the
    client) without the trees, which only the service loads, at its start."""
    code = (
        "import sys, ipd.cli.send, ipd.ocu.console; "
        "print(sorted(m for m in sys.modules if m.startswith(('ipd.trees', 'py_trees'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    code = (
        "import sys, ipd.service.controller as c; c.Controller(); print('ipd.trees.builders' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "True"


@pytest.mark.parametrize("kind", BEHAVIOURS, ids=lambda b: b.kind)
def test_each_builder_reference_resolves_to_a_tree(kind):
    target = (30.0, None) if kind.behavior is None else StairParams(7, 11, 3, 0.0)
    root = kind.tree_builder()(target, ANDROS, "predictive")
    assert root.children and root.name
