"""Whole climbs commanded by JAUS over real UDP against ``ipd run`` as a subprocess."""

from __future__ import annotations

import itertools
import json
import subprocess

import pytest
from service_harness import IPD_EXE, ServiceProcess, behaviour_report, set_behavior, status, wait_for

import jaus_codec as jc
from ipd.service.behaviours import IDLE_CODE, read_secondary_status

pytestmark = pytest.mark.slow


def _events(ticks, kind):
    return [(t["tick"], e) for t in ticks for e in t["events"] if e["event"] == kind]


def _assert_every_tick_in_order(service: ServiceProcess) -> list[dict]:
    from ipd.service.trace import read_trace

    lines = list(read_trace(service.trace))
    assert lines[0]["kind"] == "header" and lines[0]["hardware"] == "sim"
    assert lines[-1]["kind"] == "end"
    ticks = [line for line in lines if line["kind"] == "tick"]
    assert [t["tick"] for t in ticks] == list(range(len(ticks)))  # every tick, in order, no gap
    assert all(b["t"] > a["t"] for a, b in itertools.pairwise(ticks))
    assert all(abs(t["t"] - t["tick"] * 0.05) < 1e-9 for t in ticks)  # virtual clock of the sim
    assert lines[-1]["ticks"] == len(ticks)
    return ticks


def test_ascent_commanded_by_jaus_with_progress_reports(tmp_path):
    service = ServiceProcess(tmp_path, "--stairs", "7,11,12,0", "--start", "bottom")
    try:
        with service.ocu() as ocu:
            assert ocu.request_control(99)["granted"]
            _component, _instance, confirm = ocu.subscribe("behavior1", 2.0)
            assert confirm["fields"]["response_code"] == 0
            assert ocu.command(set_behavior(1), 99)["accepted"]
            reports = []
            # The reports of the service connection until the behaviour is no longer running.
            for report in ocu.reports(0x5FF2, None, 200.0):
                reports.append(report["fields"])
                if reports[-1]["presence_vector"] == 0 and len(reports) > 2:
                    break
            primary, secondary = status(ocu)  # Ready, idle again, and how the climb ended
            assert primary == 1 and read_secondary_status(secondary) == (IDLE_CODE, "SUCCESS")
    finally:
        assert service.stop() == 0
    running = [r for r in reports if r["presence_vector"]]
    assert running and all(r["parameter_3"] == 12 and r["parameter_1"] == 7 for r in running)
    steps = [r["parameter_4"] for r in running]
    stages = [r["parameter_6"] for r in running]
    assert steps[0] <= 1 and max(steps) >= 10  # the count climbs with the robot
    assert stages == sorted(stages) and stages[-1] > stages[0]  # protocol stages in order
    ticks = _assert_every_tick_in_order(service)
    ((_, done),) = _events(ticks, "complete")
    assert done["behaviour"] == "Behavior1" and done["result"] == "SUCCESS"
    assert done["steps"] == max(steps) or done["steps"] >= max(steps)
    assert any(e["event"] == "stage" for _, e in _events(ticks, "stage"))
    logged = {line["event"] for line in service.log_lines()}
    assert {"listening", "state", "accepted", "start", "stage", "step", "complete", "stopped"} <= logged


def test_descent_commanded_with_ipd_send(tmp_path):
    service = ServiceProcess(tmp_path, "--stairs", "7,11,12,90", "--start", "top")
    try:
        out = subprocess.run(
            [
                *IPD_EXE,
                "send",
                "--to",
                service.address,
                "set-behavior",
                "2",
                "--rise",
                "7",
                "--run",
                "11",
                "--steps",
                "12",
                "--heading",
                "90",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout.splitlines()[-1]) == {"message": "SetBehavior", "accepted": True}
        with service.ocu() as ocu:
            seen = []

            def finished():
                report = behaviour_report(ocu, 2)
                seen.append(report)
                return report["presence_vector"] == 0 and len(seen) > 1

            wait_for(finished, "the descent to finish")
            primary, secondary = status(ocu)
            assert primary == 1 and read_secondary_status(secondary) == (IDLE_CODE, "SUCCESS")
    finally:
        assert service.stop() == 0
    running = [r for r in seen if r["presence_vector"]]
    assert running and max(r["parameter_4"] for r in running) >= 10
    assert all(r["parameter_5"] == 90.0 for r in running)
    ticks = _assert_every_tick_in_order(service)
    ((_, done),) = _events(ticks, "complete")
    assert done["behaviour"] == "Behavior2" and done["result"] == "SUCCESS"


def test_emergency_mid_climb_stops_within_one_tick(tmp_path):
    service = ServiceProcess(tmp_path, "--stairs", "7,11,12,0", speed=20.0)
    try:
        with service.ocu() as ocu:
            assert ocu.command(set_behavior(1), 99)["accepted"]
            wait_for(lambda: behaviour_report(ocu, 1).get("parameter_4", 0) >= 3, "three steps climbed")
            # A second OCU that holds no control may still stop the robot.
            with service.ocu(source=jc.Address(5, 1, 40, 1), authority=0) as other:
                assert other.command(jc.SetEmergency(emergency_code=1), 99, take_control=False)["accepted"]
            assert status(ocu)[0] == 5
    finally:
        assert service.stop() == 0
    ticks = _assert_every_tick_in_order(service)
    ((k, _),) = [(t["tick"], t) for t in ticks if any(i["hex"][4:8] == "0600" for i in t["inbound"])]
    before, at = ticks[k - 1], ticks[k]
    assert before["state"] == "Ready_Executing_Behavior1" and before["command"]["linear_x_pct"] != 0.0
    assert at["state"] == "Emergency" and all(v == 0.0 for v in at["command"].values())
    assert all(all(v == 0.0 for v in t["command"].values()) for t in ticks[k:])


def test_malformed_and_unknown_datagrams_are_dropped_while_the_climb_goes_on(tmp_path):
    service = ServiceProcess(tmp_path, "--stairs", "7,11,12,0", speed=30.0)
    good = jc.encode(
        jc.QueryComponentStatus(), destination=jc.Address(1, 1, 99, 1), source=jc.Address(2, 1, 40, 1)
    )
    junk = [
        b"",  # empty
        b"JAUS01.0",  # OPC prefix, nothing after it
        b"\xff" * 7,  # shorter than a header
        good[:-1] + b"\x00\x00",  # data size disagrees with the buffer
        bytes(range(40)),  # noise
        jc.Header(command_code=0x7123, destination=jc.Address(1, 1, 99, 1), data_size=1).pack()
        + b"x",  # unknown code
        jc.encode(
            jc.Standby(), destination=jc.Address(1, 1, 50, 1), source=jc.Address(2, 1, 40, 1)
        ),  # not hosted
    ]
    rounds = 30
    try:
        with service.ocu() as ocu:
            assert ocu.command(set_behavior(1), 99)["accepted"]
            for _ in range(rounds):
                for datagram in junk:
                    ocu.send_raw(datagram)
                    ocu.send_raw(b"JAUS01.0" + datagram)
                assert status(ocu)[0] == 1  # still answering; also paces the bursts (UDP may drop)
            wait_for(lambda: behaviour_report(ocu, 1)["presence_vector"] == 0, "the climb to finish")
    finally:
        assert service.stop() == 0
    ticks = _assert_every_tick_in_order(service)
    ((_, done),) = _events(ticks, "complete")
    assert done["result"] == "SUCCESS"
    counters = ticks[-1]["counters"]
    assert counters["unknown"] == 2 * rounds
    # Malformed and unroutable ones are dropped before the tick: counted in each tick's inbound_dropped.
    dropped = {
        why: sum(t.get("inbound_dropped", {}).get(why, 0) for t in ticks)
        for why in ("malformed", "unroutable")
    }
    assert dropped["unroutable"] == 2 * rounds and "unroutable" not in counters
    assert dropped["malformed"] == 2 * rounds * 5  # the first five, raw and in OPC framing
    assert "malformed" not in counters
    assert counters["datagrams"] + sum(dropped.values()) >= 2 * rounds * len(junk)
