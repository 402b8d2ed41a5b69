"""Start ``ipd run`` as a subprocess on a free port and talk to it over real UDP on 127.0.0.1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ipd.cli.send import NoReply, OcuClient

IPD_EXE = [sys.executable, "-m", "ipd"]
WALL_TIMEOUT_S = 120.0  # generous: the machine is shared; no assert is about speed


class ServiceProcess:
    def __init__(self, tmp: Path, *extra: str, speed: float = 40.0, bind: str = "127.0.0.1:0") -> None:
        self.trace = tmp / "trace.jsonl"
        self.log = tmp / "service.log"
        args = [
            *IPD_EXE,
            "run",
            "--bind",
            bind,
            "--print-address",
            "--speed",
            str(speed),
            "--record",
            str(self.trace),
            "--log",
            str(self.log),
            *extra,
        ]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline() if self.proc.stdout else ""
        if not line:
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError(f"service did not start: {err}")
        self.address = json.loads(line)["bound"]
        host, port = self.address.rsplit(":", 1)
        self.to = ("127.0.0.1" if host == "0.0.0.0" else host, int(port))

    def ocu(self, **kw: Any) -> OcuClient:
        return OcuClient(self.to, timeout=kw.pop("timeout", 5.0), **kw)

    def stop(self, sig: int = signal.SIGTERM) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=30)
        finally:
            for stream in (self.proc.stdout, self.proc.stderr):
                if stream:
                    stream.close()

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait()

    def ticks(self) -> list[dict[str, Any]]:
        from ipd.service.trace import read_trace

        return [line for line in read_trace(self.trace) if line["kind"] == "tick"]

    def log_lines(self) -> list[dict[str, Any]]:
        return [json.loads(line) for line in self.log.read_text().splitlines() if line.strip()]


def wait_for(predicate, what: str, timeout: float = WALL_TIMEOUT_S, every: float = 0.05) -> Any:
    """Poll ``predicate`` until it returns something truthy (a liveness wait, not a speed assert)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            value = predicate()
        except NoReply:
            value = None
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"gave up waiting for {what}")


def status(ocu: OcuClient, component: int = 99) -> tuple[int, int]:
    import jaus_codec as jc

    reply = ocu.query(jc.QueryComponentStatus(), component, jc.ReportComponentStatus)["fields"]
    return reply["primary_status_code"], reply.get("secondary_status_code", 0)


def behaviour_report(ocu: OcuClient, n: int) -> dict[str, Any]:
    import jaus_codec as jc

    return ocu.query(jc.QueryBehavior(behavior=n), 99, jc.ReportBehavior)["fields"]


def set_behavior(n: int, steps: int = 12, rise: int = 7, run: int = 11, heading: float = 0.0) -> Any:
    import jaus_codec as jc

    return jc.SetBehavior(
        behavior=n,
        presence_vector=0b10111,
        parameter_1=rise,
        parameter_2=run,
        parameter_3=steps,
        parameter_5=heading,
    )
