"""The live Foxglove connection of ``ipd run --foxglove HOST:PORT`` and ``ipd sim --foxglove HOST:PORT``.

A Foxglove WebSocket protocol v1 server (subprotocol ``foxglove.websocket.v1``: JSON ``serverInfo``,
``advertise``, ``subscribe``/``unsubscribe``; binary Message Data, opcode 1) on the service's asyncio
loop, sending the channels of :mod:`ipd.observe.foxglove_channels`, the ones ``ipd export`` writes.

Served off the 20 Hz tick, as the status page is: the tick only calls :meth:`FoxgloveServer.offer`,
which puts the tick's record (and the simulated world's truth, a reference) in a bounded queue and
sets an event; nothing is encoded or sent in the tick. A pump task on the same loop, between ticks,
turns records into messages (only for channels someone subscribed to) and appends each client's
frames to that client's own bounded queue; one sender task per client awaits the socket. A slow or
stuck client therefore only fills its own queue, whose oldest frames are then dropped and counted
(``client_dropped``); the pump and the tick never wait for a socket. Should the pump fall behind the
tick (a starved machine), the oldest records are dropped and counted (``records_dropped``).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import socket
import struct
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import structlog

from ipd.core.profile import ANDROS, PlatformProfile
from ipd.observe.foxglove_channels import CHANNELS, STAIRS, TREE, Channel, ChannelMapper, encode, time_ns
from ipd.observe.status_http import PAGE_REFRESH_MS, StatusBindError
from ipd.service.hostport import host_port_text

SUBPROTOCOL = "foxglove.websocket.v1"
MESSAGE_DATA = 0x01  # binary opcode of Message Data (ws-protocol spec)
_DATA_HEADER = struct.Struct("<BIQ")  # opcode, subscription id, receive timestamp (ns), little-endian
RECORD_QUEUE = 200  # ticks held between the tick and the pump: 10 s at 20 Hz
CLIENT_QUEUE = 200  # frames held for one client: about 1 s of every channel at 20 Hz
LATCHED = frozenset({STAIRS.topic, TREE.topic})  # state, not a stream: sent at once on subscribing
TREE_PERIOD_S = PAGE_REFRESH_MS / 1000  # the tree's values live at most this often (statuses at once)
STOP_FLUSH_S = 1.0  # on stop, how long reading clients get to take their last frames
CLIENT_SEND_BUFFER = 64 * 1024  # bytes buffered per client (websockets and the kernel each) before it waits


class FoxgloveBindError(StatusBindError):
    """``--foxglove HOST:PORT`` could not be bound (an observer's address, as ``--http``)."""


@dataclass
class LiveStats:
    records: int = 0  # ticks offered by the tick
    records_dropped: int = 0  # ticks the pump fell behind on (oldest dropped)
    messages: int = 0  # messages built by the pump
    frames: int = 0  # frames queued to clients
    client_dropped: int = 0  # frames dropped from a full client queue (a slow or stuck client)
    first_drop_tick: int | None = None  # the tick whose frame a client's full queue first dropped
    clients: int = 0
    pump_s: float = 0.0  # time the pump spent building and queueing, perf_counter (benchmarks)


@dataclass
class _Client:
    ws: Any
    by_channel: dict[int, int] = field(default_factory=dict)  # channel id -> subscription id
    queue: deque[bytes] = field(default_factory=lambda: deque(maxlen=CLIENT_QUEUE))
    ready: asyncio.Event = field(default_factory=asyncio.Event)
    dropped: int = 0


class FoxgloveServer:
    """The Foxglove WebSocket server over a run's tick records (start/stop on the caller's loop)."""

    name = "foxglove"

    def __init__(
        self,
        host: str,
        port: int,
        header: dict[str, Any] | None = None,
        *,
        profile: PlatformProfile = ANDROS,
        truth: Callable[[], Any] | None = None,
        record_queue: int = RECORD_QUEUE,
        log_bound: bool = True,
    ) -> None:
        self.host, self.port = host, port
        self.header = dict(header or {})
        self.profile = profile
        self.truth = truth
        self.log_bound = log_bound
        self.mapper = ChannelMapper(self.header, profile)
        self.channels: dict[int, Channel] = {i: c for i, c in enumerate(CHANNELS, 1) if c.live}
        self.ids = {c.topic: i for i, c in self.channels.items()}
        self.records: deque[tuple[dict[str, Any], Any]] = deque(maxlen=record_queue)
        self.stats = LiveStats()
        self.clients: list[_Client] = []
        self.latched: dict[int, tuple[int, bytes]] = {}  # channel id -> (ns, payload) of LATCHED
        self.bound: str | None = None
        self._tree_statuses: str | None = None
        self._tree_t = -math.inf
        self._event: asyncio.Event | None = None
        self._pump: asyncio.Task[None] | None = None
        self._server: Any = None

    # -- in the tick: a reference into a bounded queue, nothing else ------------------------------------
    def offer(self, record: dict[str, Any]) -> None:
        """Hand one tick record to the pump (called by the tick; never blocks, never raises)."""
        if len(self.records) == self.records.maxlen:
            self.stats.records_dropped += 1
        self.records.append((record, self.truth() if self.truth is not None else None))
        self.stats.records += 1
        if self._event is not None:
            self._event.set()

    # -- lifecycle ------------------------------------------------------------------------------------
    async def start(self) -> str:
        from websockets.asyncio.server import serve

        self._event = asyncio.Event()
        try:
            self._server = await serve(
                self._handle,
                self.host,
                self.port,
                subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
                compression=None,  # deflate would cost the loop CPU for every frame of every client
                write_limit=CLIENT_SEND_BUFFER,
                max_size=1 << 20,
            )
        except OSError as exc:
            raise FoxgloveBindError(
                f"--foxglove {self.host}:{self.port}: cannot bind: {exc.strerror or exc}"
            ) from None
        sock = next(iter(self._server.sockets))
        host, port = sock.getsockname()[:2]
        self.bound = host_port_text(host, port)
        self._pump = asyncio.get_running_loop().create_task(self._run_pump())
        if self.log_bound:  # the service's JSON log; ``ipd sim`` says it on stderr itself
            structlog.get_logger("ipd").info("foxglove", bind=self.bound, url=f"ws://{self.bound}")
        return self.bound

    async def stop(self) -> None:
        if self._pump is not None:
            self._drain_records()  # the last ticks still reach the clients' queues
            self._pump.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._pump
            self._pump = None
        if self._server is not None:
            loop = asyncio.get_running_loop()
            end = loop.time() + STOP_FLUSH_S
            while any(c.queue for c in self.clients) and loop.time() < end:
                await asyncio.sleep(0.01)
            self._server.close()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self._server.wait_closed(), 2.0)
            self._server = None

    # -- the pump: records -> messages -> client queues, between ticks ------------------------------------
    async def _run_pump(self) -> None:
        assert self._event is not None
        while True:
            await self._event.wait()
            self._event.clear()
            while self.records:  # one record at a time: a tick that falls due runs in between
                self._drain_records(1)
                await asyncio.sleep(0)

    def _drain_records(self, limit: int | None = None) -> None:
        done = 0
        while self.records and (limit is None or done < limit):
            done += 1
            record, truth = self.records.popleft()
            start = time.perf_counter()
            self._publish(record, truth)
            self.stats.pump_s += time.perf_counter() - start

    def _wanted(self, record: dict[str, Any]) -> set[str]:
        wanted = {STAIRS.topic}  # built once, whoever listens: latched for clients that come later
        for client in self.clients:
            wanted.update(self.channels[c].topic for c in client.by_channel)
        if TREE.topic in wanted and not self._tree_due(record):
            wanted.discard(TREE.topic)
        return wanted

    def _tree_due(self, record: dict[str, Any]) -> bool:
        """The tree live: on every change of a node's status, else (values, feedback) at most once a
        status-page refresh period, as a person watching reads it; files keep every change."""
        if record.get("tree_nodes") is not None or record.get("tree") != self._tree_statuses:
            return True
        return float(record["t"]) - self._tree_t >= TREE_PERIOD_S

    def _publish(self, record: dict[str, Any], truth: Any) -> None:
        wanted = self._wanted(record)
        for channel, t, message in self.mapper.tick(record, truth, wanted=wanted):
            cid = self.ids[channel.topic]
            ns, payload = time_ns(t), encode(message)
            self.stats.messages += 1
            if channel.topic in LATCHED:
                self.latched[cid] = (ns, payload)
            if channel is TREE:
                self._tree_statuses, self._tree_t = record.get("tree"), t
            for client in self.clients:
                sub = client.by_channel.get(cid)
                if sub is not None:
                    self._queue(
                        client, _DATA_HEADER.pack(MESSAGE_DATA, sub, ns) + payload, record.get("tick")
                    )

    def _queue(self, client: _Client, frame: bytes, tick: int | None = None) -> None:
        if len(client.queue) == client.queue.maxlen:
            client.dropped += 1
            self.stats.client_dropped += 1
            if self.stats.first_drop_tick is None:
                self.stats.first_drop_tick = tick
        client.queue.append(frame)
        self.stats.frames += 1
        client.ready.set()

    # -- one connection -------------------------------------------------------------------------------
    async def _handle(self, ws: Any) -> None:
        with contextlib.suppress(OSError, AttributeError):  # bound the kernel's share of a client's backlog
            ws.transport.get_extra_info("socket").setsockopt(
                socket.SOL_SOCKET, socket.SO_SNDBUF, CLIENT_SEND_BUFFER
            )
        client = _Client(ws)
        self.clients.append(client)
        self.stats.clients += 1
        sender = asyncio.get_running_loop().create_task(self._send_loop(client))
        try:
            await ws.send(
                json.dumps(
                    {
                        "op": "serverInfo",
                        "name": "ipd (JAUS component 99)",
                        "capabilities": [],
                        "metadata": {k: json.dumps(v) for k, v in self.header.items()},
                        "sessionId": str(time.time_ns()),
                    }
                )
            )
            await ws.send(json.dumps({"op": "advertise", "channels": self._advertised()}))
            async for text in ws:
                if isinstance(text, str):
                    self._on_text(client, text)
        except Exception:  # a client that breaks the protocol or the connection is only that client's end
            pass
        finally:
            self.clients.remove(client)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    def _advertised(self) -> list[dict[str, Any]]:
        return [
            {
                "id": i,
                "topic": c.topic,
                "encoding": "json",
                "schemaName": c.schema_name,
                "schema": c.schema_bytes.decode(),
                "schemaEncoding": "jsonschema",
            }
            for i, c in self.channels.items()
        ]

    def _on_text(self, client: _Client, text: str) -> None:
        try:
            request = json.loads(text)
            op = request.get("op")
            if op == "subscribe":
                for sub in request.get("subscriptions", ()):
                    cid, sid = int(sub["channelId"]), int(sub["id"])
                    if cid in self.channels:
                        client.by_channel[cid] = sid
                        if cid in self.latched:
                            ns, payload = self.latched[cid]
                            self._queue(client, _DATA_HEADER.pack(MESSAGE_DATA, sid, ns) + payload)
            elif op == "unsubscribe":
                gone = {int(s) for s in request.get("subscriptionIds", ())}
                client.by_channel = {c: s for c, s in client.by_channel.items() if s not in gone}
        except (ValueError, TypeError, KeyError, AttributeError):
            pass  # a malformed request is ignored, as a malformed datagram is dropped

    async def _send_loop(self, client: _Client) -> None:
        while True:
            await client.ready.wait()
            client.ready.clear()
            while client.queue:
                await client.ws.send(client.queue.popleft())


# ---------------------------------------------------------------------------------- ipd sim --foxglove
def run_live_sim(
    direction: str,
    params: Any,
    host: str,
    port: int,
    *,
    record: str | None = None,
    speed: float = 1.0,
    on_bound: Callable[[str], None] | None = None,
    profile: PlatformProfile = ANDROS,
    seed: int = 0,
    controller: str = "predictive",
    disturbances: Any = (),
    start_offset_in: float | None = None,
    start_heading_deg: float | None = None,
    max_time_s: float | None = None,
) -> dict[str, Any]:
    """``ipd sim --foxglove``: the climb ``ipd sim --record`` runs (the Controller, a scripted OCU,
    the simulated world; :mod:`ipd.service.recording`), ticked on the service's own deadline loop
    (:meth:`~ipd.service.tickloop.TickLoop.run`, real time divided by ``speed``) so that it can be
    watched live, with the Foxglove server on the same loop. Returns the ``ipd sim --record`` summary."""
    return asyncio.run(
        _live_sim(
            direction,
            params,
            host,
            port,
            record=record,
            speed=speed,
            on_bound=on_bound,
            profile=profile,
            seed=seed,
            controller=controller,
            disturbances=disturbances,
            start_offset_in=start_offset_in,
            start_heading_deg=start_heading_deg,
            max_time_s=max_time_s,
        )
    )


async def _live_sim(
    direction: str,
    params: Any,
    host: str,
    port: int,
    *,
    record: str | None,
    speed: float,
    on_bound: Callable[[str], None] | None,
    profile: PlatformProfile,
    seed: int,
    controller: str,
    disturbances: Any,
    start_offset_in: float | None,
    start_heading_deg: float | None,
    max_time_s: float | None,
) -> dict[str, Any]:
    from ipd.hardware.sim import SimulatedRobot
    from ipd.service.controller import Controller
    from ipd.service.recording import ScriptedOcu, controller_header, set_behavior_message
    from ipd.service.simulate import SETTLE_S, default_max_time_s, failure_reason, world_summary
    from ipd.service.tickloop import TickLoop
    from ipd.service.trace import TraceWriter

    message = set_behavior_message(direction, params)
    robot_kw: dict[str, Any] = {"profile": profile, "seed": seed, "disturbances": tuple(disturbances)}
    if start_offset_in is not None:
        robot_kw["start_offset_in"] = start_offset_in
    if start_heading_deg is not None:
        robot_kw["start_heading_deg"] = start_heading_deg
    robot = SimulatedRobot(params, direction, **robot_kw)
    ctrl = Controller(profile, halt_controller=controller)
    world = {
        "hardware": "sim",
        "source": "ipd sim --foxglove",
        "behaviour": direction,
        "stairs": {"rise_in": params.rise_in, "run_in": params.run_in, "steps": params.steps},
        "stair_heading_deg": params.heading_deg,
        "start": "bottom" if direction == "ascend" else "top",
        "seed": seed,
    }
    header = controller_header(ctrl, **world)
    server = FoxgloveServer(host, port, header, profile=profile, truth=lambda: robot.truth, log_bound=False)
    writer = TraceWriter(record, header=header, max_bytes=0) if record else None
    limit = default_max_time_s(params) if max_time_s is None else max_time_s
    max_ticks = math.ceil(limit * profile.tick_hz)
    settle = round(SETTLE_S * profile.tick_hz)
    stop = asyncio.Event()
    state: dict[str, Any] = {"done_at": None, "max_skew": 0.0, "runner": None, "reason": "timeout"}

    def on_record(line: dict[str, Any]) -> None:
        if writer is not None:
            writer.write(line)
        server.offer(line)
        if ctrl.running is not None:
            state["runner"] = ctrl.running.runner
        state["max_skew"] = max(state["max_skew"], abs(robot.truth.skew_deg))
        k = int(line["tick"])
        if state["done_at"] is None and ocu.behavior_sent and ctrl.last_result is not None:
            state["done_at"], state["reason"] = k + 1, "complete"
        if state["done_at"] is not None and k + 1 >= state["done_at"] + settle:
            stop.set()

    loop = TickLoop(ctrl, robot, tick_s=profile.tick_s, virtual_time=True, speed=speed, record=on_record)
    ocu = ScriptedOcu(ctrl, message, lambda: loop.t)
    loop.drain = ocu.drain
    import ipd.trees.builders
    import ipd.trees.runner  # noqa: F401  (imported now, not in the tick of the first Set Behavior)

    bound = await server.start()
    if on_bound is not None:
        on_bound(bound)
    try:
        await loop.run(stop, max_ticks)
    finally:
        loop.stop_robot()
        if writer is not None:
            writer.write({"kind": "end", "t": loop.t, "reason": state["reason"], "ticks": loop.k})
            writer.close()
        await server.stop()
    truth = robot.truth
    result = ctrl.last_result or {}
    ok = result.get("result") == "SUCCESS"
    runner = state["runner"]
    why = "timeout" if state["reason"] == "timeout" else (failure_reason(runner) if runner and not ok else "")
    return {
        "direction": direction,
        "controller": controller,
        "seed": seed,
        "result": "SUCCESS" if ok else "FAILURE",
        "reason": why,
        "protocol": getattr(runner, "protocol", None),
        "stage": getattr(runner, "stage", None),
        "stage_name": getattr(runner, "stage_name", None),
        **world_summary(params, profile, truth, state["max_skew"]),
        "steps_counted": result.get("steps"),
        "sim_time_s": round(loop.t, 3),
        "ticks": loop.k,
        "trace": record,
        "foxglove": {"bind": bound, **server.stats.__dict__, "runner": loop.stats.summary()["tick_us"]}
        | {"overruns": loop.stats.overruns, "late_ticks": loop.stats.late_ticks},
    }
