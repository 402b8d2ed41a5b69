"""The live Foxglove channels (``ipd run --foxglove``, ``ipd sim --foxglove``) with real WebSocket clients:
they subscribe during a simulated run and get every tick; a client that stops reading never holds up
the tick (ticks and overruns counted, not timed)."""

from __future__ import annotations

import asyncio
import json
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from foxglove_helpers import IPD_EXE, WALL_TIMEOUT_S, FoxgloveClient, ipd

import jaus_codec as jc
from ipd.observe.replay import load_trace

pytest.importorskip("websockets")


_LIVE_SIM = """
import json, sys
from ipd.core.stair_geometry import StairParams
from ipd.observe.foxglove_live import run_live_sim

def bound(address):
    print(json.dumps({"bound": address}), flush=True)

summary = run_live_sim("ascend", StairParams(7, 11, 3, 90), "127.0.0.1", 0, seed=3, on_bound=bound,
                       speed=float(sys.argv[1]), max_time_s=float(sys.argv[2]), record=sys.argv[3])
print(json.dumps(summary), flush=True)
"""


def _start_live_sim(speed: float, max_time_s: float, record: Path) -> tuple[subprocess.Popen[str], str]:
    """The live climb of ``ipd sim --foxglove`` at ``speed`` times real time, in its own process (so
    the test's clients do not share its interpreter); its address, once bound."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _LIVE_SIM, str(speed), str(max_time_s), str(record)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline() if proc.stdout else ""
    assert line, proc.stderr.read() if proc.stderr else ""
    return proc, "ws://" + json.loads(line)["bound"]


def test_a_stuck_client_never_delays_a_tick(tmp_path: Path) -> None:
    """300 ticks at twice real time: one client reads everything, one subscribes to everything and then
    stops reading. The stuck client's queue fills and its frames are dropped (counted); every tick
    after that still runs, and the reading client gets every tick from the one it connected at."""
    proc, url = _start_live_sim(2.0, 15.0, tmp_path / "live.jsonl")

    async def clients() -> tuple[FoxgloveClient, FoxgloveClient]:
        stuck = FoxgloveClient(url, recv_buffer=4096)
        reader = FoxgloveClient(url)
        await stuck.connect()
        await reader.connect()
        await stuck.subscribe()  # everything, and then never reads again
        await reader.subscribe()
        await reader.read_until_closed()
        await stuck.ws.close()
        return stuck, reader

    _, reader = asyncio.run(clients())
    out, err = proc.communicate(timeout=WALL_TIMEOUT_S)
    assert proc.returncode == 0, err
    summary = json.loads(out.splitlines()[-1])
    live = summary["foxglove"]
    assert summary["ticks"] == 300 and summary["reason"] == "timeout"
    # From the tick the stuck client's queue was full on, a tick that waited for it would wait for
    # good (it never reads again): the ticks after it were run, and delivered to the reader. Counted,
    # not timed: late ticks and overruns depend on the machine's load and are only reported.
    assert live["first_drop_tick"] is not None and live["first_drop_tick"] < 150
    assert live["records"] == 300 and live["records_dropped"] == 0
    assert live["client_dropped"] > 0  # the stuck client's own queue overflowed
    ticks = [m["tick"] for _, m in reader.messages["/ipd/lifecycle"]]
    assert ticks == list(range(ticks[0], 300)) and ticks[0] < 100
    # the tree: the last one at once on subscribing, then on each status change (values at most
    # twice a second), each message the tree the trace folds back for its tick
    trace = load_trace(tmp_path / "live.jsonl")
    trees = [m for _, m in reader.messages["/ipd/tree"]]
    assert trees[0]["tick"] <= ticks[0] and len(trees) < len(ticks)
    for message in trees:
        assert message["rows"] == trace.tree_rows(message["tick"])
    # what the reader saw live is what the trace holds for those ticks
    lines = [json.loads(x) for x in (tmp_path / "live.jsonl").read_text().splitlines()]
    frames = {x["tick"]: x["frame"] for x in lines if x["kind"] == "tick"}
    for (ns, frame), tick in zip(reader.messages["/ipd/sensors"], ticks, strict=True):
        assert frame == frames[tick] and ns == round(tick * 0.05 * 1e9)
    (stairs,) = [m for _, m in reader.messages["/ipd/scene/stairs"]]  # latched: sent on subscribe
    assert len(stairs["entities"][0]["cubes"]) == 3
    assert len(reader.messages["/ipd/truth"]) == len(ticks)


class _Service:
    """``ipd run --foxglove 127.0.0.1:0`` as a subprocess on free ports."""

    def __init__(self, tmp: Path, *extra: str) -> None:
        args = [*IPD_EXE, "run", "--bind", "127.0.0.1:0", "--print-address", "--no-http", "--speed", "4"]
        args += ["--log", str(tmp / "service.log"), "--foxglove", "127.0.0.1:0", *extra]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline() if self.proc.stdout else ""
        assert line, self.proc.stderr.read() if self.proc.stderr else ""
        printed = json.loads(line)
        host, port = printed["bound"].rsplit(":", 1)
        self.udp = (host, int(port))
        self.url = "ws://" + printed["foxglove"]

    def stop(self) -> int:
        self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=30)
        finally:
            for stream in (self.proc.stdout, self.proc.stderr):
                if stream:
                    stream.close()


def test_run_foxglove_streams_the_service_ticks_and_its_jaus_traffic(tmp_path: Path) -> None:
    service = _Service(tmp_path)
    request = jc.encode(
        jc.RequestComponentControl(authority_code=0),
        destination=jc.Address(1, 1, 99, 1),
        source=jc.Address(2, 1, 40, 1),
        sequence_number=1,
    )

    async def watch() -> FoxgloveClient:
        client = FoxgloveClient(service.url)
        await client.connect()
        await client.subscribe("/ipd/lifecycle", "/ipd/jaus/in", "/ipd/jaus/out", "/ipd/truth", "/ipd/log")
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
            udp.sendto(request, service.udp)
        reader = asyncio.ensure_future(client.read_until_closed())
        for _ in range(int(WALL_TIMEOUT_S * 10)):  # until the request has come back out as a reply
            if client.messages.get("/ipd/jaus/out"):
                break
            await asyncio.sleep(0.1)
        await asyncio.sleep(0.5)
        assert service.stop() == 0
        await reader
        return client

    client = asyncio.run(watch())
    ticks = [m["tick"] for _, m in client.messages["/ipd/lifecycle"]]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))  # every tick, in order
    (inbound,) = [m for _, m in client.messages["/ipd/jaus/in"]]
    assert inbound["message"] == "RequestComponentControl" and inbound["hex"] == request.hex()
    assert inbound["decoded"]["header"]["source"]["component"] == 40
    out = [m for _, m in client.messages["/ipd/jaus/out"]]
    assert out[0]["decoded"]["header"]["destination"]["component"] == 40  # the reply to the OCU
    assert any(m["message"].startswith("control ") for _, m in client.messages["/ipd/log"])
    assert "/ipd/truth" in client.messages  # the simulated robot's world
    assert "/ipd/trace" not in client.channels  # files only


def test_foxglove_address_errors_are_one_line_and_exit_2() -> None:
    done = ipd("run", "--no-http", "--foxglove", "nonsense", "--max-ticks", "1")
    assert done.returncode == 2 and done.stderr.startswith("ipd run: --foxglove")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = ipd("sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "90",
                   "--foxglove", f"127.0.0.1:{port}", "--max-time", "1")  # fmt: skip
        assert done.returncode == 2
        assert done.stderr.strip().splitlines()[-1].startswith(f"ipd sim: --foxglove 127.0.0.1:{port}")
