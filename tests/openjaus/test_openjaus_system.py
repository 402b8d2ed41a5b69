"""ipd inside a real OpenJAUS 3.3 system: the stock node manager finds it, an ojCmpt OCU commands it.

Both subsystem framings (JUDP and OPC) run at once, each in a private network namespace when root
(``unshare -n``), else one after the other on 127.0.0.1/127.0.0.2 if the node manager's fixed ports
are free. Each run (``scenario.py``) holds ipd in the node manager's system tree for 60 s while the
OCU looks ipd up, takes control, drives a whole simulated climb and keeps a Report Global Pose
service connection; then the OCU shuts the IPD down and the node manager drops the subsystem.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import jaus_codec as jc
from jaus_codec.fields import SCALED

SCENARIO = Path(__file__).with_name("scenario.py")
HOLD_S = 60.0  # the criterion: the tree holds ipd for at least a minute
FRAMINGS = ("judp", "opc")
STEPS = 12  # scenario.STAIRS
SC_RATE_HZ = 5.0  # the OCU's Report Global Pose service connection


def _namespace_prefix() -> list[str] | None:
    if os.geteuid() != 0 or not shutil.which("unshare") or not shutil.which("ip"):
        return None
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    if probe.returncode != 0:
        return None
    return ["unshare", "-n", "sh", "-c", 'ip link set lo up && exec "$@"', "sh"]


def _ports_free() -> bool:
    for host, port in (("127.0.0.1", 3794), ("127.0.0.2", 3794), ("127.0.0.1", 24627), ("127.0.0.1", 24629)):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind((host, port))
            except OSError:
                return False
    return True


@pytest.fixture(scope="module")
def runs(openjaus, tmp_path_factory) -> dict[str, dict]:
    prefix = _namespace_prefix()
    if prefix is None and not _ports_free():
        pytest.skip("not root (no network namespace) and the node manager's ports 3794/24627/24629 are taken")

    def run(framing: str) -> dict:
        work = tmp_path_factory.mktemp(f"openjaus_{framing}")
        cmd = [
            *(prefix or []),
            sys.executable,
            str(SCENARIO),
            "--node-manager",
            str(openjaus.node_manager),
            "--ocu",
            str(openjaus.ocu),
            "--framing",
            framing,
            "--workdir",
            str(work),
            "--hold",
            str(HOLD_S),
        ]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=HOLD_S + 240)
        assert done.returncode == 0, done.stderr[-3000:]
        return json.loads(done.stdout.strip().splitlines()[-1])

    if prefix is not None:
        with ThreadPoolExecutor(len(FRAMINGS)) as pool:
            return dict(zip(FRAMINGS, pool.map(run, FRAMINGS), strict=True))
    return {framing: run(framing) for framing in FRAMINGS}


def _trace(result: dict) -> list[dict]:
    return [
        json.loads(line) for line in Path(result["trace"]).read_text().splitlines() if line.startswith("{")
    ]


@pytest.mark.parametrize("framing", FRAMINGS)
def test_node_manager_finds_ipd_and_holds_it_for_a_minute(runs, framing) -> None:
    r = runs[framing]
    assert r["complete_after_s"] is not None, r["first_tree"]
    assert r["held_s"] >= HOLD_S and len(r["snapshots"]) >= 10  # printed every ~5.7 s
    assert all(r["snapshots"]), r["snapshots"]
    assert r["tree_events_while_held"] == []
    # The node manager's own printout (SystemTree::toString): names from Report Identification,
    # the component's kind in parentheses from its ID, then ID.instance, and the service types
    # Report Services gave (core 0 and the component's own).
    assert r["last_tree"] == [
        "Andros-1",
        "   IPD node-1",
        "      Primitive Driver (PrimitiveDriver)-33.1",
        "         Services (2): 0, 33,",
        "      Global Pose Sensor (GlobalPoseSensor)-38.1",
        "         Services (2): 0, 38,",
        "      Intelligent Primitive Driver (Experimental/UnknownComponent)-99.1",
        "         Services (2): 0, 99,",
    ]


@pytest.mark.parametrize("framing", FRAMINGS)
def test_openjaus_ocu_climbs_through_its_node_manager(runs, framing) -> None:
    ocu = runs[framing]["ocu"]
    assert runs[framing]["ocu_rc"] == 0, ocu["lines"]
    assert ocu["lookup_33"] == "1.1.33.1" and ocu["lookup_99"] == "1.1.99.1"
    assert ocu["control_33"] == 0 and ocu["control_99"] == 0  # JAUS_CONTROL_ACCEPTED
    assert ocu["behavior_ended"] == 1 and ocu["behavior_steps"] == STEPS
    assert ocu["poses"] > 0


@pytest.mark.parametrize("framing", FRAMINGS)
def test_report_global_pose_service_connection_at_5_hz(runs, framing) -> None:
    stamps = []
    for tick in _trace(runs[framing]):
        for out in tick.get("outbound", ()):
            header, message = jc.decode(bytes.fromhex(out["hex"]))
            if isinstance(message, jc.ReportGlobalPose) and header.service_connection:
                assert header.destination.subsystem == 2 and out["framing"] == framing
                stamps.append(tick["t"])
    assert len(stamps) > 50
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])  # in controller time (the run is sped up)
    assert rate == pytest.approx(SC_RATE_HZ, rel=0.05)


@pytest.mark.parametrize("framing", FRAMINGS)
def test_shutdown_tells_the_node_manager_and_it_drops_ipd(runs, framing) -> None:
    r = runs[framing]
    assert "SHUTDOWN sent" in r["ocu"]["lines"]
    assert r["ipd_rc"] == 0
    assert any("Subsystem REMOVED" in line and "Andros-1" in line for line in r["tree_events_after_shutdown"])
    events = [
        jc.decode(bytes.fromhex(out["hex"]))
        for tick in _trace(r)
        for out in tick.get("outbound", ())
        if jc.decode_header(bytes.fromhex(out["hex"])).command_code == jc.Event.COMMAND_CODE
    ]
    assert len(events) == 1  # one configuration change in the whole run: the shutdown
    _, event = events[0]
    assert jc.decode_message(jc.Header(command_code=event.report_message_code), event.report_data).nodes == ()


def _same_but_one_lsb(ours: bytes, theirs: bytes) -> bool:
    """libjaus moves a negative scaled value one LSB toward zero on its own bytes too
    (docs/jaus_codec.md): allow that, and nothing else."""
    h1, m1 = jc.decode(ours)
    h2, m2 = jc.decode(theirs)
    if h1 != h2 or type(m1) is not type(m2):
        return False
    specs = {spec.name: spec for spec in m1.LAYOUT.fields}
    for name, value in m1.__dict__.items():
        other = m2.__dict__[name]
        spec = specs.get(name)
        if spec is not None and spec.kind == SCALED and value is not None and other is not None:
            if abs(value - other) > spec.scale * 1.01:
                return False
        elif value != other:
            return False
    return True


@pytest.mark.parametrize("framing", FRAMINGS)
def test_every_reply_decodes_and_reencodes_with_libjaus(runs, framing, libjaus) -> None:
    sent = {}
    for tick in _trace(runs[framing]):
        for out in tick.get("outbound", ()):
            assert out["framing"] == framing  # every datagram in the framing the node manager speaks
            sent.setdefault(out["hex"], out)
    codes = set()
    moved = 0
    for text in sent:
        wire = bytes.fromhex(text)
        codes.add(jc.decode_header(wire).command_code)
        back = libjaus.round_trip(wire)
        assert back is not None, f"libjaus cannot decode {jc.to_json(*jc.decode(wire))}"
        if back != wire:
            assert _same_but_one_lsb(wire, back), (text, back.hex())
            moved += 1
    discovery = {0x4202, 0x4B00, 0x4B01, 0x4B03, 0x01F3, 0x41F1}  # heartbeat, identification, ..., event
    assert discovery | {0x000F, 0x0009, 0x4402, 0x5FF2} <= codes
    assert moved < len(sent)


def test_the_whole_openjaus_run_replays_exactly(runs) -> None:
    """Heartbeats come from the tick's time and discovery answers from the inbox, so ``ipd replay``
    re-executes a node-manager run tick for tick (one framing suffices: both take the same path)."""
    done = subprocess.run(
        [sys.executable, "-m", "ipd", "replay", runs["judp"]["trace"], "--json", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["identical"] and report["final_state"] == "Shutdown"
    assert report["last_result"]["steps"] == STEPS
