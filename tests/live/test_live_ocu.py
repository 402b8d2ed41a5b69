"""The operator console, driven by Textual's own test driver (``App.run_test`` and its Pilot)."""

from __future__ import annotations

import asyncio
import subprocess
import time
from typing import Any

from live_helpers import IPD_EXE, WALL_TIMEOUT_S, LiveService

from ipd.core.stair_geometry import StairParams
from ipd.ocu.console import ConfirmScreen, JausLink, OcuApp, Telemetry

TREE = [
    {"id": 0, "name": "Set Behavior 1: ascend", "type": "Sequence", "parent": None, "status": "RUNNING"},
    {"id": 1, "name": "Align platform", "type": "AlignPlatform", "parent": 0, "status": "SUCCESS",
     "feedback": "error [-0.6] deg"},
]  # fmt: skip


class FakeLink:
    def __init__(self) -> None:
        self.performed: list[tuple[str, dict[str, Any]]] = []
        self.closed = False

    def poll(self) -> Telemetry:
        return Telemetry(
            state="Ready", running="ascend (Set Behavior 1)", step_count=5, stage=3,
            stage_name="A2.3 parallel", heading_deg=12.5, flippers_deg=(30.0, -2.0),
            aux_commanded_deg=(None, None), tree=TREE,
        )  # fmt: skip

    def perform(self, command: str, **params: Any) -> dict[str, Any]:
        self.performed.append((command, params))
        return {"message": command, "accepted": True}

    def close(self) -> None:
        self.closed = True


def _text(app: OcuApp, widget: str) -> str:
    return str(app.query_one(widget).render())


async def _until(pilot: Any, predicate: Any, what: str) -> Any:
    end = time.monotonic() + WALL_TIMEOUT_S
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        await pilot.pause(0.05)
    raise AssertionError(f"gave up waiting for {what}")


def _drive(link: Any, script: Any, **kw: Any) -> OcuApp:
    app = OcuApp(link, StairParams(7, 11, 4, 90.0), poll_s=kw.pop("poll_s", 0.2))

    async def main() -> None:
        async with app.run_test(size=(130, 45)) as pilot:
            await _until(pilot, lambda: app.polls >= 1, "the first poll")
            await script(app, pilot)

    asyncio.run(main())
    return app


def test_live_view_shows_state_steps_heading_flippers_and_the_tree():
    seen: dict[str, str] = {}

    async def script(app: OcuApp, pilot: Any) -> None:
        for name in ("state", "behaviour", "steps", "heading", "flippers", "tree"):
            seen[name] = _text(app, f"#{name}")

    link = FakeLink()
    _drive(link, script)
    assert "Ready" in seen["state"] and "ascend" in seen["behaviour"] and "A2.3 parallel" in seen["behaviour"]
    assert "5" in seen["steps"] and "12.5 deg" in seen["heading"]
    assert "front 30.0 deg" in seen["flippers"] and "rear -2.0 deg" in seen["flippers"]
    assert "Set Behavior 1: ascend" in seen["tree"] and "error [-0.6] deg" in seen["tree"]  # markup escaped
    assert link.closed and link.performed == []


def test_keys_send_the_commands_of_ipd_send():
    async def script(app: OcuApp, pilot: Any) -> None:
        for key in ("a", "s", "r", "R", "c", "up", "space"):
            await pilot.press(key)
        await _until(pilot, lambda: len(app.replies) == 7, "seven replies")

    link = FakeLink()
    app = _drive(link, script)
    commands = [c for c, _ in link.performed]
    # a poll between "up" and "space" may resend the live wrench (the IPD's tele-op watchdog)
    others = sorted(c for c in commands if c != "wrench")
    assert others == sorted(["set-behavior", "standby", "resume", "reset", "clear-emergency"])
    assert commands.count("wrench") >= 2
    ((_, ascend),) = [(c, p) for c, p in link.performed if c == "set-behavior"]
    assert ascend == {"behavior": 1, "stairs": StairParams(7, 11, 4, 90.0)}
    assert {"linear": 25.0, "turn": 0.0} in [p for c, p in link.performed if c == "wrench"]
    assert all(r["accepted"] for r in app.replies)


def test_descend_asks_first_and_no_cancels():
    async def script(app: OcuApp, pilot: Any) -> None:
        await pilot.press("d")
        await _until(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the question")
        assert "Descend" in str(app.screen.query_one("#question").render())
        await pilot.press("a")  # other keys do nothing while the question is open
        await pilot.press("n")
        await _until(pilot, lambda: not isinstance(app.screen, ConfirmScreen), "the question closed")
        await pilot.pause(0.2)
        assert link.performed == []
        await pilot.press("d")
        await _until(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the question again")
        await pilot.press("y")
        await _until(pilot, lambda: link.performed, "the descent sent")

    link = FakeLink()
    _drive(link, script)
    assert link.performed == [("set-behavior", {"behavior": 2, "stairs": StairParams(7, 11, 4, 90.0)})]


def test_emergency_is_one_key_even_with_a_question_open():
    async def script(app: OcuApp, pilot: Any) -> None:
        await pilot.press("e")
        await _until(pilot, lambda: len(link.performed) == 1, "emergency sent")
        await pilot.press("S")  # shutdown asks first
        await _until(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the question")
        await pilot.press("e")
        await _until(pilot, lambda: len(link.performed) == 2, "emergency sent from the dialog")
        await pilot.press("y")
        await _until(pilot, lambda: len(link.performed) == 3, "shutdown sent")

    link = FakeLink()
    _drive(link, script)
    assert [c for c, _ in link.performed] == ["emergency", "emergency", "shutdown"]


def test_flipper_targets_are_typed_into_a_dialog():
    async def script(app: OcuApp, pilot: Any) -> None:
        await pilot.press("x")
        await _until(pilot, lambda: app.screen.query("#front"), "the dialog")
        await pilot.press("3", "0", "enter")
        await _until(pilot, lambda: link.performed, "set-aux sent")

    link = FakeLink()
    _drive(link, script)
    assert link.performed == [("set-aux", {"front_deg": 30.0, "rear_deg": None})]


def test_console_against_the_service_climbs_and_stops_on_emergency(tmp_path):
    from ipd.cli.send import OcuClient

    service = LiveService(tmp_path, "--stairs", "7,11,4,90", speed=8.0)
    try:
        link = JausLink(OcuClient(service.to, timeout=5.0), service.url("/status"))

        async def script(app: OcuApp, pilot: Any) -> None:
            await _until(pilot, lambda: app.telemetry.state == "Ready", "Ready")
            assert "no tree running" in _text(app, "#tree")
            await pilot.press("a")
            await _until(pilot, lambda: (app.telemetry.step_count or 0) >= 1, "a step counted")
            assert app.replies[0]["accepted"] is True
            assert "ascend" in _text(app, "#behaviour") and "Stair task" in _text(app, "#tree")
            assert app.telemetry.heading_deg is not None and app.telemetry.flippers_deg[0] is not None
            await pilot.press("e")
            await _until(pilot, lambda: app.telemetry.state == "Emergency", "Emergency")
            assert "EMERGENCY" in _text(app, "#state")

        _drive(link, script)
        assert service.status()["state"] == "Emergency"
    finally:
        assert service.stop() == 0


def test_bad_arguments_are_one_line_and_exit_2():
    for args in (["--to", "nowhere"], ["--stairs", "7,11"], ["--http", "x"]):
        done = subprocess.run([*IPD_EXE, "ocu", *args], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and done.stderr.strip().count("\n") == 0, done.stderr
