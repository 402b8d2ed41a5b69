"""One OpenJAUS system with ipd in it; run by test_openjaus_system.py, in its own network namespace.

The stock ``ojNodeManager`` (subsystem 2, node 1) on 127.0.0.1 with one subsystem interface (JUDP or
OPC), and ``ipd run`` (subsystem 1) bound to 127.0.0.2:3794 with the node manager as its configured
peer (a loopback bind has no multicast). Nothing is sent by hand: the node manager finds ipd by its
heartbeats and asks it the rest. The scenario asks the node manager for its system tree (the ``t``
key) until ipd's subsystem, node and three components are in it with their identification, keeps
asking every few seconds for ``--hold`` seconds, and meanwhile runs our ojCmpt OCU (``ocu.c``),
which finds ipd through the node manager and drives a climb. It prints one JSON object.

Usage: scenario.py --node-manager PATH --ocu PATH --framing judp|opc --workdir DIR [--hold S]
"""

from __future__ import annotations

import argparse
import json
import os
import pty
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

NM_HOST, IPD_HOST = "127.0.0.1", "127.0.0.2"
TREE_POLL_S = 5.0  # how often the tree is printed while it is held
STAIRS = (7, 11, 12, 0)  # rise in, run in, steps, heading deg: ipd's default simulated flight
EXPECTED = (
    "Andros-1",
    "IPD node-1",
    "Primitive Driver",
    "Global Pose Sensor",
    "Intelligent Primitive Driver",
)

CONF = """[JAUS]
SubsystemId: 2
NodeId: 1
Subsystem_Identification: OCUSubsystem
Node_Identification: OCUNode

[Component_Communications]
JAUS_OPC_UDP_Interface: true
OpenJAUS_UDP_Interface: true

[Node_Communications]
Enabled: false

[Subsystem_Communications]
Enabled: true
{interface}_Interface: true
{interface}_IP_Address: {host}
"""


class Console:
    """The node manager's console: a pty for its output (so it is line-buffered), a pipe for keys."""

    def __init__(self, binary: str, workdir: Path) -> None:
        master, slave = pty.openpty()
        self.proc = subprocess.Popen([binary], cwd=workdir, stdin=subprocess.PIPE, stdout=slave, stderr=slave)
        os.close(slave)
        self.master = master
        self.text = ""
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except OSError:
                return
            if not chunk:
                return
            with self.lock:
                self.text += chunk.decode("latin-1").replace("\r", "")

    def key(self, key: bytes) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(key)
        self.proc.stdin.flush()

    def tree(self) -> str:
        """Print the system tree and return what it printed."""
        with self.lock:
            mark = len(self.text)
        self.key(b"t")
        time.sleep(0.7)
        with self.lock:
            return self.text[mark:]

    def stop(self) -> None:
        try:
            self.key(b"\x1b")
            self.proc.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()


def ipd_subtree(tree: str) -> list[str]:
    """The lines of subsystem 1's block in a printed tree."""
    lines, inside = [], False
    for line in tree.splitlines():
        if line and not line.startswith(" "):
            inside = line.strip() == "Andros-1"
        if inside and line.strip():
            lines.append(line.rstrip())
    return lines


def complete(tree: str) -> bool:
    block = "\n".join(ipd_subtree(tree))
    return all(name in block for name in EXPECTED) and all(f"-{c}.1" in block for c in (33, 38, 99))


def lost_events(text: str) -> list[str]:
    """The node manager's lines saying a subsystem, node or component left its tree."""
    return [line.strip() for line in text.splitlines() if "REMOVED" in line or "TIMEOUT" in line]


def parse_ocu(text: str) -> dict[str, object]:
    out: dict[str, object] = {"lines": text.splitlines()}
    for line in text.splitlines():
        key, _, rest = line.partition(" ")
        if key == "LOOKUP":
            cmpt, address = rest.split()
            out[f"lookup_{cmpt}"] = address
        elif key == "CONTROL":
            cmpt, code = rest.split()
            out[f"control_{cmpt}"] = int(code)
        elif key == "BEHAVIOR":
            out.update({f"behavior_{k}": int(v) for k, v in (kv.split("=") for kv in rest.split())})
        elif key == "POSES":
            count, rate = rest.split()
            out["poses"], out["pose_rate_wall_hz"] = int(count), float(rate)
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--node-manager", required=True)
    ap.add_argument("--ocu", required=True)
    ap.add_argument("--framing", choices=("judp", "opc"), required=True)
    ap.add_argument("--workdir", required=True)
    ap.add_argument("--hold", type=float, default=60.0)
    ap.add_argument("--speed", type=float, default=5.0)
    ap.add_argument("--timeout", type=float, default=40.0)
    args = ap.parse_args()
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    interface = "JUDP" if args.framing == "judp" else "JAUS_OPC_UDP"
    (work / "nodeManager.conf").write_text(CONF.format(interface=interface, host=NM_HOST))
    result: dict[str, object] = {"framing": args.framing}
    console = Console(args.node_manager, work)
    time.sleep(1.0)  # its sockets open before ipd's first heartbeat
    trace = work / "trace.jsonl"
    ipd = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ipd",
            "run",
            "--bind",
            f"{IPD_HOST}:3794",
            "--peer",
            f"{args.framing}://{NM_HOST}:3794",
            "--no-http",
            "--speed",
            str(args.speed),
            "--record",
            str(trace),
            "--log",
            str(work / "ipd.log"),
            "--stairs",
            ",".join(map(str, STAIRS)),
        ],
        stdout=subprocess.DEVNULL,
        stderr=open(work / "ipd.stderr", "w"),  # noqa: SIM115
    )
    ocu = None
    try:
        t0 = time.monotonic()
        tree = ""
        while time.monotonic() - t0 < args.timeout and not complete(tree):
            tree = console.tree()
        result["complete_after_s"] = round(time.monotonic() - t0, 1) if complete(tree) else None
        result["first_tree"] = ipd_subtree(tree)
        if not complete(tree):
            with console.lock:
                result["console_tail"] = console.text[-3000:]
            return print(json.dumps(result)) or 0
        ocu = subprocess.Popen(
            [args.ocu, *map(str, STAIRS[:3]), str(STAIRS[3]), str(args.timeout)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        held_from = time.monotonic()
        snapshots = []
        while time.monotonic() - held_from < args.hold:
            time.sleep(TREE_POLL_S)
            snapshots.append(complete(console.tree()))
        result["held_s"] = round(time.monotonic() - held_from, 1)
        result["snapshots"] = snapshots
        result["last_tree"] = ipd_subtree(console.tree())
        with console.lock:
            result["tree_events_while_held"] = lost_events(console.text)
        # The OCU's last act: Shutdown to the IPD. ipd then sends the node manager's configuration
        # event the empty configuration, and the node manager removes the subsystem at once.
        out, _ = ocu.communicate("shutdown\n", timeout=args.timeout + 30)
        result["ocu_rc"] = ocu.returncode
        result["ocu"] = parse_ocu(out)
        ipd.wait(timeout=20)
        gone_by = time.monotonic() + 3.0
        while time.monotonic() < gone_by and not lost_events(console.text):
            time.sleep(0.1)
        with console.lock:
            result["tree_events_after_shutdown"] = lost_events(console.text)
    finally:
        if ocu is not None and ocu.poll() is None:
            ocu.kill()
        ipd.send_signal(signal.SIGTERM)
        try:
            ipd.wait(timeout=20)
        except subprocess.TimeoutExpired:
            ipd.kill()
        console.stop()
        result["ipd_rc"] = ipd.returncode
        result["trace"] = str(trace)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
