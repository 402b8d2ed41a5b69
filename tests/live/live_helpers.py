"""Helpers for the live status page and console tests (imported by name: this folder has no __init__)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

IPD_EXE = [sys.executable, "-m", "ipd"]
WALL_TIMEOUT_S = 120.0  # liveness only: the machine is shared, nothing asserts speed


class LiveService:
    """``ipd run`` as a subprocess on free UDP and HTTP ports of 127.0.0.1."""

    def __init__(self, tmp: Path, *extra: str, speed: float = 10.0, http: str | None = "127.0.0.1:0") -> None:
        self.log = tmp / "service.log"
        args = [*IPD_EXE, "run", "--bind", "127.0.0.1:0", "--print-address", "--speed", str(speed)]
        args += ["--log", str(self.log), *(["--http", http] if http else ["--no-http"]), *extra]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline() if self.proc.stdout else ""
        if not line:
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError(f"service did not start: {err}")
        self.printed: dict[str, Any] = json.loads(line)
        self.address = self.printed["bound"]
        host, port = self.address.rsplit(":", 1)
        self.to = (host, int(port))
        self.http = self.printed.get("http")

    def url(self, path: str) -> str:
        return f"http://{self.http}{path}"

    def get(self, path: str) -> tuple[int, str, bytes]:
        with urllib.request.urlopen(self.url(path), timeout=10) as reply:
            return reply.status, reply.headers.get("Content-Type", ""), reply.read()

    def status(self) -> dict[str, Any]:
        return json.loads(self.get("/status")[2])

    def ocu(self, **kw: Any) -> Any:
        from ipd.cli.send import OcuClient

        return OcuClient(self.to, timeout=kw.pop("timeout", 5.0), **kw)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            raise
        finally:
            for stream in (self.proc.stdout, self.proc.stderr):
                if stream:
                    stream.close()


def wait_for(predicate: Any, what: str, timeout: float = WALL_TIMEOUT_S, every: float = 0.05) -> Any:
    """Poll ``predicate`` until it returns something truthy (a liveness wait, not a speed assert)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"gave up waiting for {what}")


def ascend_message(steps: int = 12) -> Any:
    import jaus_codec as jc

    return jc.SetBehavior(
        behavior=1, presence_vector=0b10111, parameter_1=7, parameter_2=11, parameter_3=steps, parameter_5=0.0
    )
