"""Issue 14 item 7: what an operator sees. ``ipd send`` prints why a command was refused (the
service's ``/status`` ``last_refusal``: RA 3.3's NAK has no field for it), and ``/status`` says how
the last behaviour ended, after a later one is stopped by an emergency. Over real UDP and HTTP."""

from __future__ import annotations

import json
import subprocess

from service_harness import IPD_EXE, wait_for
from test_trace_safety import Service

from ipd.service.behaviours import IDLE_CODE, read_secondary_status


def _send(service: Service, *args: str) -> tuple[int, dict]:
    to = f"{service.to[0]}:{service.to[1]}"
    done = subprocess.run(
        [*IPD_EXE, "send", "--to", to, "--http", service.http, "--timeout", "5", *args],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert "Traceback" not in done.stderr, done.stderr
    return done.returncode, json.loads(done.stdout.splitlines()[-1])


def test_send_prints_the_reason_and_status_the_outcome(tmp_path):
    service = Service(tmp_path / "t.jsonl", tmp_path / "service.log")
    try:
        code, reply = _send(service, "set-behavior", "3", "--rise", "7", "--run", "11", "--steps", "3",
                            "--heading", "0")  # fmt: skip
        assert code == 1 and reply["accepted"] is False
        assert reply["reason"].startswith("behaviour 3 is not defined")
        code, reply = _send(service, "set-behavior", "1", "--rise", "7", "--run", "11", "--steps", "12",
                            "--heading", "0")  # fmt: skip
        assert code == 0 and reply == {"message": "SetBehavior", "accepted": True}
        wait_for(lambda: service.status_page()["stage"], "the climb under way")
        code, reply = _send(service, "emergency")
        assert code == 0 and reply["accepted"]
        outcome = wait_for(lambda: service.status_page()["last_outcome"], "the outcome")
        assert outcome["result"] == "EMERGENCY" and outcome["behaviour"] == "Behavior1"
        # Over JAUS: Report Component Status, the outcome in the secondary code's second byte.
        code, reply = _send(service, "query-status")
        assert code == 0 and reply["fields"]["primary_status_code"] == 5  # Emergency
        assert read_secondary_status(reply["fields"]["secondary_status_code"]) == (IDLE_CODE, "EMERGENCY")
        code, reply = _send(service, "set-behavior", "1", "--rise", "7", "--run", "11", "--steps", "12",
                            "--heading", "0")  # fmt: skip
        assert code == 1 and "Emergency" in reply["reason"]  # refused in Emergency, and says so
    finally:
        assert service.stop() == 0


def test_a_status_page_of_another_service_gives_no_reason(tmp_path):
    ours = Service(tmp_path / "a.jsonl", tmp_path / "a.log")
    other = Service(tmp_path / "b.jsonl", tmp_path / "b.log")
    try:
        to = f"{ours.to[0]}:{ours.to[1]}"
        done = subprocess.run(
            [*IPD_EXE, "send", "--to", to, "--http", other.http, "--timeout", "5", "set-behavior", "3",
             "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0"],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert done.returncode == 1
        assert json.loads(done.stdout) == {"message": "SetBehavior", "accepted": False}
    finally:
        ours.stop()
        other.stop()
