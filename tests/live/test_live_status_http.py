"""The status page's HTTP side: over a fake source (the mapping), and against ``ipd run`` (the hook)."""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
from typing import Any

import aiohttp
import pytest
from live_helpers import IPD_EXE, LiveService, ascend_message, wait_for
from prometheus_client.parser import text_string_to_metric_families

from ipd.observe.status_http import MetricsSnapshot, StatusServer

ROWS = [
    {"id": 0, "name": "Set Behavior 1: ascend", "type": "Sequence", "parent": None, "status": "RUNNING"},
    {"id": 1, "name": "Align platform", "type": "AlignPlatform", "parent": 0, "status": "SUCCESS",
     "feedback": "error -0.6 deg", "error_deg": -0.6},
    {"id": 2, "name": "Stair counter guard", "type": "StairCounterGuard", "parent": 0, "status": "RUNNING",
     "steps": 4},
]  # fmt: skip


class FakeSource:
    def __init__(self) -> None:
        self.steps = 4
        self.reads = 0

    def status(self) -> dict[str, Any]:
        self.reads += 1
        return {"state": "Ready_Executing_Behavior1", "tick": 120, "t": 6.0, "behaviour": "Behavior1",
                "behaviour_name": "ascend", "stage": 3, "stage_name": "A2.3 front tracks parallel",
                "step_count": self.steps, "heading_deg": 1.5,
                "flippers": {"front_deg": 30.0, "rear_deg": 0.0}, "counters": {"refused": 2}}  # fmt: skip

    def tree_snapshot(self) -> list[dict[str, Any]]:
        return ROWS

    def metrics(self) -> MetricsSnapshot:
        return MetricsSnapshot(
            (0.001, 0.01), [5, 3, 2], 0.25, 10, 2, 1, 42, 2, {"malformed": 3, "unknown": 1}, not_allowed=5
        )


async def _fetch_all(server: StatusServer, paths: list[str]) -> dict[str, tuple[int, str, str]]:
    bound = await server.start()
    assert bound is not None
    out = {}
    try:
        async with aiohttp.ClientSession() as session:
            for path in paths:
                async with session.get(f"http://{bound}{path}") as reply:
                    out[path] = (reply.status, reply.headers["Content-Type"], await reply.text())
    finally:
        await server.stop()
    return out


def _fetch(paths: list[str], source: Any = None) -> dict[str, tuple[int, str, str]]:
    return asyncio.run(_fetch_all(StatusServer(source or FakeSource(), "127.0.0.1", 0, required=True), paths))


def test_status_is_the_source_as_json():
    (code, ctype, body) = _fetch(["/status"])["/status"]
    assert code == 200 and ctype.startswith("application/json")
    assert json.loads(body) == FakeSource().status()


def test_metrics_are_prometheus_text_with_a_cumulative_histogram():
    code, ctype, body = _fetch(["/metrics"])["/metrics"]
    assert code == 200 and ctype.startswith("text/plain")
    families = {f.name: f for f in text_string_to_metric_families(body)}
    hist = {s.labels.get("le"): s.value for s in families["ipd_tick_duration_seconds"].samples
            if s.name.endswith("_bucket")}  # fmt: skip
    assert hist == {"0.001": 5, "0.01": 8, "+Inf": 10}  # cumulative over the source's per-bucket counts
    sample = {
        (s.name, tuple(sorted(s.labels.items()))): s.value for f in families.values() for s in f.samples
    }
    assert sample[("ipd_tick_duration_seconds_count", ())] == 10
    assert sample[("ipd_tick_duration_seconds_sum", ())] == 0.25
    assert sample[("ipd_tick_overruns_total", ())] == 2
    assert sample[("ipd_datagrams_in_total", ())] == 42
    assert sample[("ipd_refused_total", ())] == 2
    assert sample[("ipd_not_allowed_total", ())] == 5  # refused: the sender is off the allow-list
    assert sample[("ipd_dropped_total", (("reason", "malformed"),))] == 3
    assert sample[("ipd_dropped_total", (("reason", "unknown"),))] == 1


def test_tree_dot_and_svg_show_every_node_with_its_status():
    got = _fetch(["/tree.dot", "/tree.svg"])
    code, _, dot = got["/tree.dot"]
    assert code == 200 and dot.startswith("digraph")
    for row in ROWS:
        assert row["name"] in dot
    assert "steps counted 4" in dot  # the title carries the step count
    code, ctype, svg = got["/tree.svg"]
    if code == 503:  # no Graphviz on this machine: the page says how to get it
        assert "install Graphviz" in svg
        pytest.skip("Graphviz's dot is not installed")
    assert code == 200 and ctype == "image/svg+xml" and "<svg" in svg
    assert all(row["name"] in svg for row in ROWS)


def test_tree_svg_without_graphviz_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # no dot on PATH
    got = _fetch(["/tree.svg", "/"])
    code, _, text = got["/tree.svg"]
    assert code == 503 and "install Graphviz" in text
    code, _, page = got["/"]
    assert code == 200 and "install Graphviz" in page and "Align platform" in page  # dot text instead


def test_page_shows_state_and_refreshes_itself():
    code, ctype, page = _fetch(["/"])["/"]
    assert code == 200 and ctype.startswith("text/html")
    assert '<td id="steps">4</td>' in page and "Ready_Executing_Behavior1" in page
    assert "setInterval(refresh" in page and 'fetch("/status"' in page


def test_a_taken_port_is_a_warning_by_default_and_an_error_when_asked_for():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert asyncio.run(StatusServer(FakeSource(), "127.0.0.1", port).start()) is None
        with pytest.raises(OSError, match="cannot bind"):
            asyncio.run(StatusServer(FakeSource(), "127.0.0.1", port, required=True).start())
        done = subprocess.run(
            [*IPD_EXE, "run", "--bind", "127.0.0.1:0", "--http", f"127.0.0.1:{port}", "--max-ticks", "5"],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "cannot bind" in done.stderr


def test_bad_http_address_is_a_usage_error():
    done = subprocess.run([*IPD_EXE, "run", "--http", "nowhere"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--http" in done.stderr


def test_no_http_serves_no_page(tmp_path):
    service = LiveService(tmp_path, http=None)
    try:
        assert service.http is None and "bound" in service.printed
    finally:
        assert service.stop() == 0


def _counters(service: LiveService) -> dict[tuple[str, tuple], float]:
    body = service.get("/metrics")[2].decode()
    return {
        (s.name, tuple(sorted(s.labels.items()))): s.value
        for f in text_string_to_metric_families(body)
        for s in f.samples
    }


def test_live_service_status_metrics_and_tree_during_a_climb(tmp_path):
    import jaus_codec as jc

    service = LiveService(tmp_path, "--stairs", "7,11,12,0", speed=10.0)
    try:
        idle = service.status()
        assert idle["state"] in ("Initialize", "Ready", "Ready_Idle") and idle["behaviour"] is None
        assert service.get("/tree.dot")[2].decode().count("no tree running") == 1
        with service.ocu() as ocu, service.ocu(authority=1, source=jc.Address(2, 1, 40, 2)) as low:
            assert ocu.command(ascend_message(), 99)["accepted"]
            first = wait_for(
                lambda: (s := service.status())["behaviour"] == "Behavior1" and s, "ascent running"
            )
            assert first["parameters"]["parameter_3"] == 12 and first["behaviour_name"] == "ascend"
            assert {"front_deg", "rear_deg"} == set(first["flippers"]) and "heading_deg" in first
            climbed = wait_for(lambda: (s := service.status())["step_count"] >= 2 and s, "two steps counted")
            assert climbed["tick"] > first["tick"] and climbed["tree"]
            assert any(r["status"] == "RUNNING" for r in climbed["tree"])
            # Bad input is counted by the page, and the climb goes on.
            before = _counters(service)
            low.send_raw(b"JAUS01.0\x00\x01garbage")  # malformed
            assert low.command(jc.Standby(), 99)["accepted"] is False  # control refused to the low OCU
            after = wait_for(
                lambda: (
                    (c := _counters(service))[("ipd_dropped_total", (("reason", "malformed"),))] >= 1 and c
                ),
                "the malformed datagram counted",
            )
            assert (
                after[("ipd_datagrams_in_total", ())] >= before[("ipd_datagrams_in_total", ())] + 2
            )  # garbage + request control
            assert after[("ipd_refused_total", ())] >= before[("ipd_refused_total", ())] + 1
            refusal = service.status()["last_refusal"]  # the reason the NAK cannot carry (RA 3.3)
            assert refusal["message"] == "RequestComponentControl" and "authority" in refusal["reason"]
            assert (
                after[("ipd_tick_duration_seconds_count", ())]
                > before[("ipd_tick_duration_seconds_count", ())]
            )
            assert service.status()["behaviour"] == "Behavior1"
            dot = service.get("/tree.dot")[2].decode()
            assert "Stair task" in dot and "#ffe27a" in dot  # a running node is amber
            live = subprocess.run([*IPD_EXE, "dot", "--live", service.http], capture_output=True, text=True)
            assert live.returncode == 0 and live.stdout.startswith("digraph")
            assert service.status()["last_outcome"] is None
            assert ocu.command(jc.SetEmergency(emergency_code=1), 99, take_control=False)["accepted"]
            stopped = wait_for(lambda: (s := service.status())["last_outcome"] and s, "the outcome shown")
            outcome = stopped["last_outcome"]
            assert (outcome["behaviour"], outcome["result"], outcome["reason"]) == (
                "Behavior1",
                "EMERGENCY",
                "Set Emergency",
            )
            assert stopped["last_result"] is None and stopped["state"] == "Emergency"
    finally:
        assert service.stop() == 0
