"""The status page in a real headless Chromium (Debian's ``chromium``; ``.ci/run`` installs it).

The page loads, shows the tree (Graphviz svg inline) and, during a simulated climb commanded over
JAUS, the step count on the page changes without a reload: the page refreshes itself. Driven over
the DevTools protocol (aiohttp's websocket client); a screenshot is saved in the test's tmp dir.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

import aiohttp
import pytest
from live_helpers import WALL_TIMEOUT_S, LiveService, ascend_message

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [
    pytest.mark.skipif(
        CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install chromium)"
    ),
    pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed"),
]
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--window-size=1200,1400",
]  # fmt: skip


def _chromium(tmp: Path, *args: str) -> list[str]:
    profile = tmp / f"profile-{time.monotonic_ns()}"
    profile.mkdir()
    return [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", *args]


class DevTools:
    """Just enough of the DevTools protocol: evaluate an expression, take a screenshot."""

    def __init__(self, ws: aiohttp.ClientWebSocketResponse) -> None:
        self.ws = ws
        self.ids = itertools.count(1)

    async def call(self, method: str, **params: Any) -> dict[str, Any]:
        n = next(self.ids)
        await self.ws.send_json({"id": n, "method": method, "params": params})
        while True:
            reply = json.loads((await self.ws.receive(timeout=30)).data)
            if reply.get("id") == n:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    async def js(self, expression: str) -> Any:
        result = await self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return result["result"].get("value")

    async def until(self, expression: str, what: str) -> Any:
        end = time.monotonic() + WALL_TIMEOUT_S
        while time.monotonic() < end:
            value = await self.js(expression)
            if value:
                return value
            await asyncio.sleep(0.1)
        raise AssertionError(f"gave up waiting for {what}")


async def _page_target(profile_port_file: Path, url: str) -> str:
    end = time.monotonic() + WALL_TIMEOUT_S
    async with aiohttp.ClientSession() as session:
        while time.monotonic() < end:
            if profile_port_file.exists() and profile_port_file.read_text().strip():
                port = int(profile_port_file.read_text().split()[0])
                async with session.get(f"http://127.0.0.1:{port}/json/list") as reply:
                    for target in await reply.json():
                        if target.get("type") == "page" and target.get("url", "").startswith(url):
                            return target["webSocketDebuggerUrl"]
            await asyncio.sleep(0.1)
    raise AssertionError("chromium's DevTools endpoint never appeared")


async def _watch_climb(service: LiveService, args: list[str], profile: Path, shot: Path) -> dict[str, Any]:
    page_url = service.url("/")
    browser = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        ws_url = await _page_target(profile / "DevToolsActivePort", page_url)
        async with aiohttp.ClientSession() as session, session.ws_connect(ws_url, max_msg_size=0) as ws:
            tools = DevTools(ws)
            await tools.until(
                "document.readyState === 'complete' && !!document.querySelector('#tree svg')", "load"
            )
            await tools.js("window.__same_page = 'yes'")  # gone if the page reloaded itself
            before = await tools.js("document.getElementById('steps').textContent")
            with service.ocu() as ocu:
                assert ocu.command(ascend_message(), 99)["accepted"]
            seen = {before}
            end = time.monotonic() + WALL_TIMEOUT_S
            while time.monotonic() < end:
                steps = await tools.js("document.getElementById('steps').textContent")
                seen.add(steps)
                if steps.isdigit() and int(steps) >= 3:
                    break
                await asyncio.sleep(0.1)
            tree = await tools.until(
                "Array.from(document.querySelectorAll('#tree svg g.node')).map(n => n.textContent).join('|')",
                "the tree's nodes",
            )
            state = {
                "before": before,
                "seen": seen,
                "tree": tree,
                "behaviour": await tools.js("document.getElementById('behaviour').textContent"),
                "same_page": await tools.js("window.__same_page"),
                "title": await tools.js("document.title"),
            }
            png = await tools.call("Page.captureScreenshot", format="png")
            shot.write_bytes(base64.b64decode(png["data"]))
            return state
    finally:
        browser.terminate()
        try:
            browser.wait(timeout=20)
        except subprocess.TimeoutExpired:
            browser.kill()
            browser.wait()


def test_page_shows_the_tree_and_the_step_count_changes_during_a_climb(tmp_path):
    service = LiveService(tmp_path, "--stairs", "7,11,12,0", speed=8.0)
    try:
        profile = tmp_path / "profile"
        profile.mkdir()
        args = [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-port=0"]
        state = asyncio.run(
            _watch_climb(service, [*args, service.url("/")], profile, tmp_path / "status.png")
        )
    finally:
        assert service.stop() == 0
    assert state["title"] == "ipd: live status"
    assert state["same_page"] == "yes"  # updated in place, not reloaded
    assert len(state["seen"]) >= 3  # the step count changed on the page, more than once
    assert any(s.isdigit() and int(s) >= 3 for s in state["seen"])
    assert "ascend" in state["behaviour"]
    assert "Set Behavior 1: ascend" in state["tree"] and "Stair task" in state["tree"]
    shot = (tmp_path / "status.png").read_bytes()
    assert shot[:8] == b"\x89PNG\r\n\x1a\n" and len(shot) > 5_000


def test_dump_dom_and_screenshot_without_devtools(tmp_path):
    service = LiveService(tmp_path, speed=1.0)
    try:
        url = service.url("/")
        dom = subprocess.run(
            _chromium(tmp_path, "--dump-dom", url), capture_output=True, text=True, timeout=120
        )
        shot = tmp_path / "idle.png"
        done = subprocess.run(
            _chromium(tmp_path, f"--screenshot={shot}", url), capture_output=True, text=True, timeout=120
        )
    finally:
        assert service.stop() == 0
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert 'id="steps"' in dom.stdout and "<svg" in dom.stdout and "no tree running" in dom.stdout
    assert done.returncode == 0, done.stderr[-2000:]
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
