"""Helpers for the MCAP export and live Foxglove tests (imported by name: this folder has no __init__)."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

IPD_EXE = [sys.executable, "-m", "ipd"]
CLIMB = ["ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "90", "--seed", "3"]
WALL_TIMEOUT_S = 120.0  # liveness only: the machine is shared, nothing asserts speed
SUBPROTOCOL = "foxglove.websocket.v1"


def ipd(*args: str, timeout: float = WALL_TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*IPD_EXE, *args], capture_output=True, text=True, timeout=timeout)


def record_climb(path: Path, *extra: str) -> Path:
    done = ipd("sim", *CLIMB, "--record", str(path), *extra)
    assert done.returncode in (0, 1), done.stderr
    return path


def read_mcap(path: Path) -> dict[str, list[tuple[int, int, Any]]]:
    """topic -> [(log_time ns, sequence, decoded JSON)], in file order, read with the mcap reader."""
    from mcap.reader import make_reader

    out: dict[str, list[tuple[int, int, Any]]] = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json"
            assert schema is not None and schema.encoding == "jsonschema"
            out.setdefault(channel.topic, []).append(
                (message.log_time, message.sequence, json.loads(message.data))
            )
    for items in out.values():
        items.sort(key=lambda item: item[1])
    return out


class FoxgloveClient:
    """A real Foxglove WebSocket protocol client (``websockets``): advertise, subscribe, Message Data.

    ``recv_buffer``: a small kernel receive buffer, so that a client that stops reading backs the
    server up after a few frames rather than after megabytes."""

    def __init__(self, url: str, recv_buffer: int | None = None) -> None:
        self.url = url
        self.recv_buffer = recv_buffer
        self.ws: Any = None
        self.channels: dict[str, dict[str, Any]] = {}
        self.info: dict[str, Any] = {}
        self.by_sub: dict[int, str] = {}
        self.messages: dict[str, list[tuple[int, Any]]] = {}

    async def connect(self) -> None:
        from websockets.asyncio.client import connect

        host, port = self.url.removeprefix("ws://").rsplit(":", 1)
        sock = None
        if self.recv_buffer is not None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.recv_buffer)
            sock.connect((host, int(port)))
        self.ws = await connect(self.url, subprotocols=[SUBPROTOCOL], sock=sock, max_size=None)  # type: ignore[list-item]
        assert self.ws.subprotocol == SUBPROTOCOL
        self.info = json.loads(await self.ws.recv())
        advertise = json.loads(await self.ws.recv())
        assert (self.info["op"], advertise["op"]) == ("serverInfo", "advertise")
        self.channels = {c["topic"]: c for c in advertise["channels"]}

    async def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics or tuple(self.channels):
            sid = 1000 + self.channels[topic]["id"]
            self.by_sub[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def _take(self, frame: bytes) -> None:
        opcode, sid, ns = struct.unpack_from("<BIQ", frame)
        assert opcode == 0x01
        self.messages.setdefault(self.by_sub[sid], []).append((ns, json.loads(frame[13:])))

    async def read_until_closed(self, idle_s: float = 30.0) -> None:
        """Read Message Data until the server closes (liveness bound ``idle_s`` between frames)."""
        from websockets.exceptions import ConnectionClosed

        try:
            while True:
                frame = await asyncio.wait_for(self.ws.recv(), idle_s)
                if isinstance(frame, bytes):
                    self._take(frame)
        except ConnectionClosed:
            return
