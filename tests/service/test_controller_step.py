"""The pure controller, in process: routing, refusals, safety, determinism (the premise of replay)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

import jaus_codec as jc
from ipd.core.frames import STOP
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.behaviours import BY_KIND, read_secondary_status
from ipd.service.controller import Controller, Inbound

OCU = jc.Address(2, 1, 40, 1)
IPD = jc.Address(1, 1, 99, 1)
PD = jc.Address(1, 1, 33, 1)
PEER = "127.0.0.1:4000"
STAIRS = StairParams(7, 11, 12, 0.0)


def datagram(message, to=IPD, source=OCU, ack=1) -> Inbound:
    return Inbound(0.0, jc.encode(message, destination=to, source=source, ack_nak=ack), PEER, "opc")


def unknown_code(code: int = 0x7777) -> bytes:
    """A well-formed message under a command code nobody defines."""
    return jc.Header(command_code=code, destination=IPD, source=OCU, data_size=2).pack() + b"ab"


def replies(result) -> list[tuple[jc.Header, jc.Message]]:
    return [jc.decode(o.data) for o in result.outbox]


def acks(result) -> dict[str, int]:
    return {type(m).__name__: h.ack_nak for h, m in replies(result) if h.ack_nak in (2, 3)}


class Bench:
    """A controller on the simulated robot, ticked by hand."""

    def __init__(self, direction: str = "ascend", seed: int = 0):
        self.robot = SimulatedRobot(STAIRS, direction, ANDROS, seed=seed)
        self.c = Controller()
        self.k = 0

    def tick(self, *inbox: Inbound, frame_edit=None):
        t = self.k * 0.05
        frame = self.robot.read(t)
        if frame_edit:
            frame = frame_edit(frame)
        result = self.c.step(t, frame, list(inbox))
        self.robot.write(result.command, t)
        self.k += 1
        return result

    def control(self):
        return self.tick(datagram(jc.RequestComponentControl(authority_code=6), ack=0))


def set_behavior(n=1, **params):
    values = {"parameter_1": 7, "parameter_2": 11, "parameter_3": 12, "parameter_5": 0.0, **params}
    pv = sum(1 << (int(k[-1]) - 1) for k, v in values.items() if v is not None)
    return jc.SetBehavior(behavior=n, presence_vector=pv, **values)


def test_initialize_then_ready_and_control_needed():
    b = Bench()
    first = b.tick()
    assert b.c.state == "Ready_Idle"
    assert first.record["events"][0]["event"] == "state"
    r = b.tick(datagram(jc.Standby()))
    assert acks(r) == {"Standby": 2} and b.c.state == "Ready_Idle"
    b.control()
    r = b.tick(datagram(jc.Standby()))
    assert acks(r) == {"Standby": 3} and b.c.state == "Standby"


@pytest.mark.parametrize(
    ("message", "reason"),
    [
        (set_behavior(3), "behaviour 3"),
        (set_behavior(1, parameter_3=None), "parameter 3 is required"),
        (set_behavior(1, parameter_1=0), "out of range"),
        (jc.SetAuxiliaryActuators(presence_vector=1, aux_actuator_1=10.0), "aux actuator 1 is not present"),
        (jc.SetAuxiliaryActuators(presence_vector=1 << 4, aux_actuator_5=math.radians(120)), "outside"),
    ],
)
def test_refused_commands_say_why(message, reason):
    b = Bench()
    b.tick()
    b.control()
    r = b.tick(datagram(message))
    refused = [e for e in r.record["events"] if e["event"] == "refused"]
    assert len(refused) == 1 and reason in refused[0]["reason"]
    assert b.c.state == "Ready_Idle"
    assert next(iter(acks(r).values())) == 2


def test_routing_and_malformed_are_counted_without_reply():
    b = Bench()
    b.tick()
    good = jc.encode(jc.QueryComponentStatus(), destination=IPD, source=OCU)
    inbox = [
        Inbound(0.0, b"", PEER, "raw"),
        Inbound(0.0, good[:10], PEER, "raw"),
        Inbound(0.0, good[:-1] + b"\x00\x00", PEER, "raw"),
        Inbound(
            0.0,
            jc.encode(jc.QueryComponentStatus(), destination=jc.Address(1, 1, 50, 1), source=OCU),
            PEER,
            "opc",
        ),
        Inbound(
            0.0,
            jc.encode(jc.QueryComponentStatus(), destination=jc.Address(9, 1, 99, 1), source=OCU),
            PEER,
            "opc",
        ),
        Inbound(0.0, unknown_code(), PEER, "opc"),
        Inbound(0.0, good, PEER, "raw"),
    ]
    r = b.tick(*inbox)
    counters = r.record["counters"]
    assert counters["malformed"] == 3 and counters["unroutable"] == 2 and counters["unknown"] == 1
    assert counters["datagrams"] == 7
    assert [type(m).__name__ for _, m in replies(r)] == ["ReportComponentStatus"]
    assert r.outbox[0].framing == "raw" and r.outbox[0].peer == PEER


def test_status_reports_of_all_three_components():
    b = Bench()
    b.tick()
    r = b.tick(*(datagram(jc.QueryComponentStatus(), to=jc.Address(1, 1, c, 1), ack=0) for c in (33, 38, 99)))
    got = replies(r)
    assert sorted(h.source.component for h, _ in got) == [33, 38, 99]
    assert all(m.primary_status_code == 1 for _, m in got)


def test_behaviour_runs_reports_progress_and_teleop_is_refused_meanwhile():
    b = Bench()
    b.tick()
    b.control()
    b.tick(datagram(jc.RequestComponentControl(authority_code=6), to=PD, ack=0))
    r = b.tick(datagram(set_behavior(1)))
    assert acks(r) == {"SetBehavior": 3} and b.c.state == "Ready_Executing_Behavior1"
    moving = False
    for _ in range(400):
        r = b.tick()
        moving |= not r.command.is_stop
    assert moving
    r = b.tick(datagram(jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=50.0), to=PD))
    assert acks(r) == {"SetWrenchEffort": 2}
    r = b.tick(datagram(jc.QueryBehavior(behavior=1), ack=0), datagram(jc.QueryBehavior(behavior=2), ack=0))
    (_, one), (_, two) = replies(r)
    assert one.presence_vector == 0b111111 and (one.parameter_1, one.parameter_3, one.parameter_5) == (
        7,
        12,
        0.0,
    )
    assert one.parameter_6 >= 1.0  # past the opening sequence
    assert two.presence_vector == 0


def test_teleop_when_idle_and_stopped_by_standby():
    b = Bench()
    b.tick()
    b.tick(datagram(jc.RequestComponentControl(authority_code=6), to=PD, ack=0))
    r = b.tick(
        datagram(
            jc.SetWrenchEffort(
                presence_vector=0b100001, propulsive_linear_x=30.0, propulsive_rotational_z=-10.0
            ),
            to=PD,
        )
    )
    assert acks(r) == {"SetWrenchEffort": 3}
    assert r.command.linear_x_pct == pytest.approx(30.0, abs=0.01)  # scaled short on the wire
    assert r.command.rotational_z_pct == pytest.approx(-10.0, abs=0.01)
    b.control()
    r = b.tick(datagram(jc.Standby()))
    assert r.command == STOP


def test_teleop_wrench_lapses_when_the_ocu_stops_sending():
    """The tele-operation watchdog: an OCU that goes silent stops the robot (profile.teleop_timeout_s)."""
    b = Bench()
    b.tick()
    b.tick(datagram(jc.RequestComponentControl(authority_code=6), to=PD, ack=0))
    wrench = jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=40.0)
    r = b.tick(datagram(wrench, to=PD))
    assert r.command.linear_x_pct == pytest.approx(40.0, abs=0.01)
    ticks = round(ANDROS.teleop_timeout_s / ANDROS.tick_s)
    for _ in range(ticks - 1):
        assert not b.tick().command.is_stop  # still inside the timeout
    r = b.tick(datagram(wrench, to=PD))  # refreshed: alive for another timeout
    for _ in range(ticks - 1):
        assert not b.tick().command.is_stop
    events = []
    for _ in range(2):  # the boundary tick may go either way in floating point
        r = b.tick()
        events += r.record["events"]
    assert r.command.is_stop
    assert [e["event"] for e in events].count("teleop_timeout") == 1
    assert b.tick().command.is_stop


def test_emergency_stops_on_the_tick_that_applies_it():
    b = Bench()
    b.tick()
    b.control()
    b.tick(datagram(set_behavior(1)))
    for _ in range(100):
        r = b.tick()
    assert not r.command.is_stop
    r = b.tick(datagram(jc.SetEmergency(emergency_code=1), source=jc.Address(7, 1, 40, 1)))  # not in control
    assert r.command == STOP and b.c.state == "Emergency"
    assert any(e["event"] == "halted" for e in r.record["events"])
    assert b.tick().command == STOP


@pytest.mark.parametrize("status_outcome", [True, False])
def test_report_component_status_says_how_the_last_behaviour_ended(status_outcome):
    """Second byte of the secondary status code: the outcome once idle (RA 3.3 leaves the field to
    the component); without ``status_outcome`` (traces recorded before it) the running code alone."""
    b = Bench()
    b.c = Controller(status_outcome=status_outcome)
    b.tick()
    b.control()

    def secondary():
        (reply,) = [m for h, m in replies(b.tick(datagram(jc.QueryComponentStatus(), ack=0)))]
        return read_secondary_status(reply.secondary_status_code)

    assert secondary() == (0, None)  # nothing has ended yet
    b.tick(datagram(set_behavior(1)))
    assert secondary() == (BY_KIND["Behavior1"].running_code, None)  # running
    b.tick(datagram(jc.SetEmergency(emergency_code=1)))
    assert secondary() == (0, "EMERGENCY" if status_outcome else None)


def test_stale_sensor_fails_within_the_tick_and_reset_recovers():
    b = Bench()
    b.tick()
    b.control()
    b.tick(datagram(set_behavior(1)))
    for _ in range(100):
        b.tick()

    def silent(frame):
        return replace(frame, compass_age_s=1.0)

    r = b.tick(frame_edit=silent)
    assert r.command == STOP and b.c.state == "Failure"
    r = b.tick(datagram(jc.Reset()), frame_edit=silent)
    assert b.c.state == "Initialize" and r.command == STOP
    b.tick()
    assert b.c.state == "Ready_Idle"


def test_device_fault_fails():
    b = Bench()
    b.tick()
    b.tick(frame_edit=lambda f: replace(f, faults=("andros:closed",)))
    assert b.c.state == "Failure"


def test_same_inputs_same_records():
    """Replay's premise: the controller is a function of (t, frame, inbox)."""

    def run() -> list[str]:
        b = Bench(seed=5)
        out = [json.dumps(b.tick().record)]
        out.append(json.dumps(b.control().record))
        out.append(json.dumps(b.tick(datagram(set_behavior(1))).record))
        out.extend(json.dumps(b.tick().record) for _ in range(300))
        return out

    assert run() == run()


def test_the_tree_as_it_ended_is_kept_for_the_status_page_until_the_next_behaviour():
    b = Bench()
    b.tick()
    b.control()
    b.tick(datagram(set_behavior(1)))  # the flight the world has: a wrong one now ends FAILURE
    assert b.c.last_tree is None
    for _ in range(4000):
        b.tick()
        if b.c.last_result is not None:
            break
    assert b.c.last_result["result"] == "SUCCESS" and b.c.running is None
    kind, rows = b.c.last_tree
    assert kind == "Behavior1" and rows[0]["parent"] is None
    assert rows[0]["status"] == "SUCCESS"  # the statuses before the halt, not py_trees' INVALID after it
    b.tick(datagram(set_behavior(1, parameter_3=3)))
    assert b.c.last_tree is None  # a new behaviour: the live tree again


def _climb_until_ended(b: Bench, ticks: int = 3000) -> None:
    for _ in range(ticks):
        b.tick()
        if b.c.running is None:
            return


def test_a_refusal_keeps_its_reason_for_the_operator():
    b = Bench()
    b.tick()
    assert b.c.last_refusal is None
    b.control()
    b.tick(datagram(set_behavior(1, parameter_1=30)))
    refusal = b.c.last_refusal
    assert refusal["message"] == "SetBehavior" and refusal["component"] == 99
    assert "out of range" in refusal["reason"] and refusal["t"] == pytest.approx(0.1)
    b.tick(datagram(jc.Resume()))  # Ready already: not allowed
    assert b.c.last_refusal["message"] == "Resume" and "not allowed" in b.c.last_refusal["reason"]


def test_the_outcome_of_a_completed_climb():
    b = Bench()
    b.robot = SimulatedRobot(StairParams(7, 11, 3, 0.0), "ascend", ANDROS, seed=0)  # the flight commanded
    b.tick()
    b.control()
    b.tick(datagram(set_behavior(1, parameter_3=3)))
    _climb_until_ended(b)
    outcome = b.c.last_outcome
    assert outcome["result"] == "SUCCESS" and outcome["reason"] is None
    assert (outcome["behaviour"], outcome["name"], outcome["steps"]) == ("Behavior1", "ascend", 3)
    assert outcome["t"] == b.c.last_result["t"]


@pytest.mark.parametrize(
    ("stop", "result", "reason"),
    [
        (lambda b: b.tick(datagram(jc.SetEmergency(emergency_code=1), ack=0)), "EMERGENCY", "Set Emergency"),
        (lambda b: b.tick(datagram(jc.Standby())), "STOPPED", "Standby"),
        (lambda b: b.tick(datagram(set_behavior(2))), "STOPPED", "replaced by SetBehavior"),
        (
            lambda b: b.tick(frame_edit=lambda f: replace(f, compass_age_s=1.0)),
            "FAILURE",
            "sensor fault: compass",
        ),
    ],
    ids=["emergency", "operator", "replaced", "sensor"],
)
def test_the_outcome_of_a_climb_that_was_stopped(stop, result, reason):
    """An emergency, the operator or a fault ends the climb: the outcome says which, while
    ``last_result`` (the trace's) keeps only climbs that completed."""
    b = Bench()
    b.tick()
    b.control()
    b.tick(datagram(set_behavior(1)))
    for _ in range(100):
        b.tick()
    stop(b)
    outcome = b.c.last_outcome
    assert (outcome["behaviour"], outcome["result"], outcome["reason"]) == ("Behavior1", result, reason)
    assert b.c.last_result is None


def test_a_failed_tree_names_the_node_that_failed():
    """A tree that fails on its own: the outcome's reason is the failing node and its feedback."""
    b = Bench()
    b.tick()
    b.control()
    b.tick(datagram(set_behavior(1)))

    def stuck(frame):  # the compass stays fresh but reads 90 deg off the stairs whatever the robot does
        return replace(frame, heading_deg=90.0)

    for _ in range(3000):
        b.tick(frame_edit=stuck)
        if b.c.running is None:
            break
    outcome = b.c.last_outcome
    assert outcome["result"] == "FAILURE" and "Align platform: timed out after 60 s" in outcome["reason"]
    assert b.c.last_result["result"] == "FAILURE"
