"""Every lifecycle transition, component control and the CLI faces, over real UDP on 127.0.0.1."""

from __future__ import annotations

import json
import signal
import subprocess

import pytest
from service_harness import IPD_EXE, ServiceProcess, set_behavior, status, wait_for

import jaus_codec as jc
from ipd.service.behaviours import read_secondary_status
from ipd.service.trace import read_trace

INIT, READY, STANDBY, SHUTDOWN, FAILURE, EMERGENCY = 0, 1, 2, 3, 4, 5


def test_every_lifecycle_transition(tmp_path):
    service = ServiceProcess(tmp_path, speed=5.0)
    with service.ocu() as ocu:
        assert status(ocu) == (READY, 0)  # Initialize -> Ready once the sensors are healthy
        # (primary status, running code, last outcome): Report Component Status's two codes.
        stopped = "STOPPED"
        steps = [
            (jc.Standby(), (STANDBY, 0, None)),
            (jc.Resume(), (READY, 0, None)),
            (set_behavior(1), (READY, 2, None)),  # Ready/Idle -> Executing/Behavior1
            (jc.Standby(), (STANDBY, 0, stopped)),  # leaving Executing halts the tree, and says so
            (jc.Resume(), (READY, 0, stopped)),
            (jc.SetAuxiliaryActuators(presence_vector=1 << 4, aux_actuator_5=0.5), (READY, 1, None)),
            (set_behavior(2), (READY, 3, None)),  # a new command replaces the running one
            (jc.Reset(), (READY, 0, stopped)),  # Reset -> Initialize -> Ready (sensors healthy)
            (jc.SetEmergency(emergency_code=1), (EMERGENCY, 0, stopped)),  # nothing ran: it stays
            (jc.Reset(), (EMERGENCY, 0, stopped)),  # refused: only Clear Emergency leaves an emergency
            (jc.ClearEmergency(emergency_code=1), (STANDBY, 0, stopped)),
            (jc.Resume(), (READY, 0, stopped)),
        ]

        def codes(component: int = 99) -> tuple[int, int, str | None]:
            primary, secondary = status(ocu, component)
            return (primary, *read_secondary_status(secondary))

        for message, expected in steps:
            ocu.command(message, 99)
            assert codes() == expected, type(message).__name__
        for component in (33, 38):  # one node, one lifecycle: all three report it
            assert codes(component) == (READY, 0, stopped)
        assert ocu.command(jc.Shutdown(), 99)["accepted"]
        assert service.proc.wait(timeout=30) == 0  # Shutdown stops the robot and ends the service
    service.stop()
    ticks = service.ticks()
    states = [t["state"] for t in ticks]
    assert states[-1] == "Shutdown" and ticks[-1]["status_code"] == SHUTDOWN
    halts = [e for t in ticks for e in t["events"] if e["event"] == "halted"]
    assert [h["behaviour"] for h in halts] == ["Behavior1", "AuxActuators", "Behavior2"]
    triggers = [e["trigger"] for t in ticks for e in t["events"] if e["event"] == "state"]
    assert triggers[0] == "initialized" and "clear_emergency" in triggers and triggers[-1] == "shutdown"


def test_failure_on_a_silent_sensor_and_reset_recovers(tmp_path):
    # The simulated compass goes silent from t = 20 s to t = 50 s (virtual time, 5x real time).
    service = ServiceProcess(tmp_path, "--dropout", "compass@20+30", speed=5.0)
    try:
        with service.ocu() as ocu:
            assert ocu.command(set_behavior(1), 99)["accepted"]
            wait_for(lambda: status(ocu)[0] == FAILURE, "Failure after the compass timeout")
            assert ocu.command(jc.Reset(), 99)["accepted"]
            # Reset -> Initialize; it stays there while the compass is silent, then Ready.
            wait_for(lambda: status(ocu)[0] == READY, "Ready once the compass is back")
    finally:
        assert service.stop() == 0
    ticks = service.ticks()
    k = next(i for i, t in enumerate(ticks) if t["state"] == "Failure")
    assert ticks[k - 1]["state"] == "Ready_Executing_Behavior1"
    assert all(v == 0.0 for v in ticks[k]["command"].values())  # stopped within the tick
    failure = next(e for e in ticks[k]["events"] if e["event"] == "failure")
    assert "compass" in failure["devices"]
    assert ticks[k]["frame"]["compass_age_s"] > 0.25
    assert any(t["state"] == "Initialize" for t in ticks[k:])


def test_control_refused_to_a_lower_authority_ocu(tmp_path):
    service = ServiceProcess(tmp_path, speed=5.0)
    try:
        first = service.ocu(source=jc.Address(2, 1, 40, 1), authority=6)
        second = service.ocu(source=jc.Address(3, 1, 40, 1), authority=3)
        third = service.ocu(source=jc.Address(4, 1, 40, 1), authority=9)
        assert first.request_control(99)["granted"]
        refused = second.request_control(99)
        assert not refused["granted"] and refused["reply"]["message"] == "RejectComponentControl"
        result = second.command(jc.Standby(), 99, take_control=False)
        assert result == {"message": "Standby", "accepted": False}
        assert status(second) == (READY, 0)  # queries need no control
        control = second.query(jc.QueryComponentControl(), 99, jc.ReportComponentControl)["fields"]
        assert (control["subsystem_id"], control["component_id"], control["authority_code"]) == (2, 40, 6)
        # A higher authority takes control; the first OCU is told with Reject Component Control.
        assert third.request_control(99)["granted"]
        header, _message = first.await_reply(lambda h, m: isinstance(m, jc.RejectComponentControl))
        assert header.source.component == 99
        assert first.command(jc.Standby(), 99, take_control=False)["accepted"] is False
        for ocu in (first, second, third):
            ocu.close()
    finally:
        assert service.stop() == 0
    ticks = service.ticks()
    refusals = [e for t in ticks for e in t["events"] if e["event"] == "refused"]
    assert {r["source"] for r in refusals} == {"3.1.40.1"}  # its control request, refused by the tick
    assert all("authority" in r["reason"] for r in refusals)
    # The Standbys from OCUs not in control were refused before the tick (NAKed at once): counted
    # and sampled on the next tick line, or on the end line when none followed.
    lines = read_trace(service.trace)
    dropped = [t["inbound_dropped"] for t in lines if t.get("inbound_dropped")]
    assert sum(d.get("not_in_control", 0) for d in dropped) == 2
    heads = [bytes.fromhex(s["head"]) for d in dropped for s in d["sample"] if s["why"] == "not_in_control"]
    assert {str(jc.Address.from_wire(h[8:12])) for h in heads} == {"3.1.40.1", "2.1.40.1"}  # the sources


def test_ipd_send_faces(tmp_path):
    service = ServiceProcess(tmp_path, speed=5.0)

    def send(*args):
        out = subprocess.run(
            [*IPD_EXE, "send", "--to", service.address, *args], capture_output=True, text=True, timeout=60
        )
        return out.returncode, [json.loads(line) for line in out.stdout.splitlines()]

    try:
        code, (reply,) = send("query-status")
        assert code == 0 and reply["fields"]["primary_status_code"] == READY
        code, (reply,) = send("query-pose")
        assert code == 0 and "yaw_rad" in reply["fields"] and reply["header"]["source"]["component"] == 38
        code, (reply,) = send("set-aux", "--front-deg", "20")
        assert code == 0 and reply["accepted"]
        code, (reply,) = send("query-aux")
        assert abs(reply["fields"]["aux_actuator_5"] - 0.349) < 0.01
        code, (reply,) = send(
            "set-behavior", "3", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0"
        )
        assert code == 1 and reply["message"] == "SetBehavior" and reply["accepted"] is False
        # The reason, read from the service's own status page (absent when 8080 was not free for it).
        assert reply.get("reason", "behaviour 3 is not defined").startswith("behaviour 3 is not defined")
        code, lines = send("subscribe", "status", "--rate", "10", "--count", "3")
        assert code == 0 and lines[0]["message"] == "ConfirmServiceConnection" and len(lines) == 4
        assert all(line["header"]["service_connection"] for line in lines[1:])
        code, (reply,) = send("standby")
        assert code == 0 and reply["accepted"]
        code, (reply,) = send("resume")
        assert code == 0 and reply["accepted"]
    finally:
        assert service.stop(signal.SIGINT) == 0  # SIGINT stops the robot and exits 0
    assert service.log_lines()[-1]["event"] == "stopped"
    from ipd.service.trace import read_trace

    assert list(read_trace(service.trace))[-1]["reason"] == "SIGINT"


@pytest.mark.parametrize(
    "args",
    [
        ["run", "--stairs", "7,11"],
        ["run", "--bind", "nowhere"],
        ["run", "--config", "/nonexistent/robot.toml"],
        ["send", "--to", "localhost", "query-status"],
        ["send", "set-aux"],
    ],
)
def test_usage_errors_are_one_line_exit_2(args):
    out = subprocess.run([*IPD_EXE, *args], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_send_without_a_service_gives_up(tmp_path):
    out = subprocess.run(
        [*IPD_EXE, "send", "--to", "127.0.0.1:9", "--timeout", "0.3", "query-status"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 1 and "error" in json.loads(out.stdout)
