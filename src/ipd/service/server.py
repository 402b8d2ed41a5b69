"""The controller service: a JAUS node on UDP around the 20 Hz runner (``ipd run``).

The network side is asyncio and does no deciding: each datagram is told apart by framing
(``jaus_codec.framing``: OpenJAUS OPC ``JAUS01.0`` prefix, JUDP, or a raw message), stamped with the
controller's clock, and queued; the controller decodes it at the start of the next tick (so replay
re-executes decoding too). Replies go back to the sender's address in the framing it used. SIGINT
and SIGTERM stop the robot, close the trace and exit 0.

Logging: structlog, one JSON object a line, to stderr or a file, through a queue drained by a
writer thread, so a slow terminal or disk never stalls the tick.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import ipaddress
import json
import logging
import queue
import signal
import socket
import sys
import threading
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO, Any

import structlog

from ipd.core.frames import STOP
from ipd.hardware.base import Hardware
from ipd.service.controller import Controller, Inbound, Outbound, Screened
from ipd.service.hostport import host_port_text, parse_host_port
from ipd.service.tickloop import TickLoop, TickStats
from ipd.service.trace import TraceWriter, command_to_json
from jaus_codec import DecodeError
from jaus_codec import framing as jf

RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024
QUEUE_LIMIT = 10_000  # datagrams held between two ticks before new ones are dropped (and counted)
MULTICAST_TTL = 16  # OpenJAUS JUDP_DEFAULT_SUBSYSTEM_TTL (per AS5669): a site's routed subnets, no further


# ------------------------------------------------------------------------------------------ logging
class QueuedWriter:
    """A file-like whose ``write`` only enqueues; a daemon thread does the blocking write."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream
        self.dropped = 0
        self._queue: queue.Queue[str | None] = queue.Queue(maxsize=100_000)
        self._thread = threading.Thread(target=self._drain, name="ipd-log", daemon=True)
        self._thread.start()

    def write(self, text: str) -> int:
        try:
            self._queue.put_nowait(text)
        except queue.Full:
            self.dropped += 1
        return len(text)

    def flush(self) -> None:
        pass

    def _drain(self) -> None:
        while (text := self._queue.get()) is not None:
            try:
                self.stream.write(text)
                if self._queue.empty():
                    self.stream.flush()
            except (OSError, ValueError):
                pass

    def close(self, timeout: float = 2.0) -> None:
        self._queue.put(None)
        self._thread.join(timeout)
        with contextlib.suppress(OSError, ValueError):
            self.stream.flush()


def configure_logging(stream: IO[str] | None = None, level: str = "info") -> QueuedWriter:
    """structlog -> JSON lines through a :class:`QueuedWriter` (stderr by default)."""
    writer = QueuedWriter(stream or sys.stderr)
    structlog.configure(
        processors=[
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True, key="ts"),
            structlog.processors.JSONRenderer(sort_keys=False, default=str),
        ],
        wrapper_class=structlog.make_filtering_bound_logger(getattr(logging, level.upper(), logging.INFO)),
        logger_factory=structlog.WriteLoggerFactory(file=writer),  # type: ignore[arg-type]
        cache_logger_on_first_use=False,
    )
    return writer


_WARN_EVENTS = frozenset({"refused", "dropped", "failure", "preempted"})


def log_event(event: dict[str, Any]) -> None:
    """One controller event (state change, command accepted/refused, stage, step) as a log line."""
    log = structlog.get_logger("ipd")
    detail = dict(event)
    kind = detail.pop("event")
    (log.warning if kind in _WARN_EVENTS else log.info)(kind, **detail)


class EventLog:
    """:func:`log_event` with warnings rate-limited, for a service under a flood.

    Per kind of warning event (refused, dropped, ...) at most ``burst`` lines a second of controller
    time; the rest are counted and, when the second is over, summed up in one ``suppressed`` line
    (``{"kind": ..., "suppressed": K}``). Info events (state, stage, step) are never held back. The
    trace keeps every event either way."""

    def __init__(self, burst: int = 10, window_s: float = 1.0) -> None:
        self.burst = burst
        self.window_s = window_s
        self.window_t: float | None = None
        self.counts: Counter[str] = Counter()
        self.suppressed: Counter[str] = Counter()

    def __call__(self, event: dict[str, Any]) -> None:
        kind = event.get("event", "")
        if kind in _WARN_EVENTS:
            t = float(event.get("t", 0.0))
            if self.window_t is None or t - self.window_t >= self.window_s:
                self.flush()
                self.window_t = t
            self.counts[kind] += 1
            if self.counts[kind] > self.burst:
                self.suppressed[kind] += 1
                return
        log_event(event)

    def flush(self) -> None:
        """Say what was held back in the window that ends now."""
        log = structlog.get_logger("ipd")
        for kind, count in sorted(self.suppressed.items()):
            log.warning("suppressed", kind=kind, suppressed=count, window_s=self.window_s, t=self.window_t)
        self.counts.clear()
        self.suppressed.clear()


# ------------------------------------------------------------------------------------ the datagrams
def peer_text(addr: Any) -> str:
    """A socket address as the controller's ``peer``: ``HOST:PORT``."""
    return host_port_text(addr[0], addr[1])


class DatagramQueue:
    """What the UDP side fills and the tick drains; bounded, overflow counted.

    With ``screen`` (the controller's, ``Controller.screen``), a datagram that cannot be decoded
    (malformed), is for no component of this node (unroutable) or is a command the tick would
    refuse as unauthorised (not_allowed, not_in_control; its NAK is sent at once) is dropped here,
    before the tick: it could change nothing but a counter, and one trace record each would let a
    flood fill the disk and rotate the start of a recording away. It is counted (``junk``), and the
    tick line says how many and keeps a bounded sample (:meth:`annotate`): the first
    ``SAMPLE_BYTES`` of the first ``SAMPLE_PER_S`` of each second. The log says so at most once a
    second, with the counts.

    With ``prepare`` (``Controller.preparation``) and ``defer`` (:func:`off_the_tick`), a datagram
    whose behaviour needs something built first (a flight's model) is held, with every datagram
    after it in arrival order, until ``defer`` has built it off the tick: the tick that starts the
    behaviour then finds it ready and keeps its 50 ms. Nothing the tick sees changes but when.
    """

    SAMPLE_PER_S = 8
    SAMPLE_BYTES = 16  # a JAUS header (16 bytes, RA 3.3) and no more

    def __init__(
        self,
        clock: Callable[[], float],
        limit: int = QUEUE_LIMIT,
        screen: Callable[[bytes, str, str, float], Screened | None] | None = None,
        prepare: Callable[[bytes], Callable[[], object] | None] | None = None,
        defer: Callable[[Callable[[], object], Callable[[BaseException | None], None]], None] | None = None,
    ) -> None:
        self.clock = clock
        self.limit = limit
        self.screen = screen
        self.prepare = prepare if defer is not None else None
        self.defer = defer
        self.items: deque[Inbound] = deque()
        self.held: deque[Inbound] = deque()  # behind a preparation still running, in arrival order
        self.preparing = False
        self.prepared = 0  # preparations finished
        self.overflow = 0
        self.received = 0
        self.junk: Counter[str] = Counter()  # since start, by reason
        self._tick_junk: Counter[str] = Counter()  # since the last tick
        self._sample: list[dict[str, Any]] = []
        self._second: int | None = None
        self._sampled = 0
        self._logged: Counter[str] = Counter()  # since the last log line
        self._log_second: int | None = None

    def put(self, datagram: bytes, addr: Any) -> list[Outbound]:
        """Queue a datagram's messages for the next tick; returns the replies to send now (the
        NAKs of screened commands that asked for one)."""
        self.received += 1
        if len(self.items) + len(self.held) >= self.limit:
            self.overflow += 1
            return []
        try:
            framing, messages = jf.unwrap_all(datagram)
        except DecodeError:  # bad framing: malformed (dropped below), or for the controller to drop
            framing, messages = jf.Framing.RAW, [bytes(datagram)]
        t, peer, replies = self.clock(), peer_text(addr), []
        for data in messages:
            verdict = self.screen(data, peer, str(framing), t) if self.screen is not None else None
            if verdict is None:
                self._take(Inbound(t, data, peer, str(framing)))
                continue
            self._drop(verdict.why, t, peer, data)
            if verdict.reply is not None:
                replies.append(verdict.reply)
        return replies

    def _take(self, item: Inbound) -> None:
        """For the next tick, or held behind a preparation (its own, or one still running)."""
        if self.preparing:
            self.held.append(item)
            return
        work = self.prepare(item.data) if self.prepare is not None else None
        if work is None:
            self.items.append(item)
            return
        assert self.defer is not None
        self.preparing = True
        self.held.append(item)
        self.defer(work, self._prepared)

    def _prepared(self, error: BaseException | None) -> None:
        """A preparation ended (called on the event loop): its datagram, then those held behind it,
        go on to the tick. A preparation that failed only leaves the tick to build it (and report)."""
        self.preparing = False
        self.prepared += 1
        if error is not None:
            structlog.get_logger("ipd").warning("preparation_failed", error=repr(error))
        held, self.held = self.held, deque()
        self.items.append(held.popleft())
        for item in held:
            self._take(item)

    def _drop(self, why: str, t: float, peer: str, data: bytes) -> None:
        self.junk[why] += 1
        self._tick_junk[why] += 1
        second = int(t)
        if second != self._second:
            self._second, self._sampled = second, 0
        if self._sampled < self.SAMPLE_PER_S:
            self._sampled += 1
            head = data[: self.SAMPLE_BYTES].hex()
            self._sample.append({"t": t, "peer": peer, "why": why, "bytes": len(data), "head": head})
        self._logged[why] += 1
        if second != self._log_second:
            self._log_second = second
            structlog.get_logger("ipd").warning(
                "datagrams_dropped",
                **dict(self._logged),
                note="malformed, unroutable or unauthorised, counted; at most one line a second",
            )
            self._logged.clear()

    def annotate(self, line: dict[str, Any]) -> dict[str, Any]:
        """A tick line with the datagrams dropped since the last tick (``inbound_dropped``)."""
        if self._tick_junk:
            line["inbound_dropped"] = {**self._tick_junk, "sample": self._sample}
            self._tick_junk = Counter()
            self._sample = []
        return line

    def drain(self) -> list[Inbound]:
        items = list(self.items)
        self.items.clear()
        return items


def off_the_tick(
    loop: asyncio.AbstractEventLoop, executor: concurrent.futures.Executor
) -> Callable[[Callable[[], object], Callable[[BaseException | None], None]], None]:
    """``DatagramQueue``'s ``defer``: run the work on ``executor`` (a thread, not the loop the
    tick runs on) and call ``done(error)`` back on the loop."""

    def defer(work: Callable[[], object], done: Callable[[BaseException | None], None]) -> None:
        future = loop.run_in_executor(executor, work)
        future.add_done_callback(lambda f: done(None if f.cancelled() else f.exception()))

    return defer


class JausProtocol(asyncio.DatagramProtocol):
    def __init__(self, inbox: DatagramQueue) -> None:
        self.inbox = inbox
        self.transport: asyncio.DatagramTransport | None = None
        self.send_errors = 0

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: Any) -> None:
        for reply in self.inbox.put(data, addr):
            self.send(reply)

    def error_received(self, exc: Exception) -> None:  # e.g. ICMP port unreachable from a gone OCU
        self.send_errors += 1

    def send(self, out: Outbound) -> None:
        if self.transport is None:
            return
        try:
            datagram = jf.wrap(out.data, out.framing)
            self.transport.sendto(datagram, parse_host_port(out.peer))
        except (OSError, ValueError):
            self.send_errors += 1


# ------------------------------------------------------------------------------------- the service
def _fan_out(*groups: list[Callable[[dict[str, Any]], None]]) -> Callable[[dict[str, Any]], None] | None:
    """One record callback for the tick from the trace writer's and the observers' (None if none)."""
    sinks = [sink for group in groups for sink in group]
    if not sinks:
        return None
    if len(sinks) == 1:
        return sinks[0]

    def record(line: dict[str, Any]) -> None:
        for sink in sinks:
            sink(line)

    return record


class StartError(Exception):
    """The service could not start (its port is taken, its trace cannot be created): one line."""


def trace_notice(kind: str, **detail: Any) -> None:
    """What the trace writer tells the log: recording stopped (once, with why), or rotation deleted
    the oldest part (so the trace no longer starts at tick 0)."""
    log = structlog.get_logger("ipd")
    if kind == "recording_stopped":
        log.error(
            "recording_stopped", **detail, note="the service goes on; the trace keeps every line before"
        )
    else:
        log.warning(kind, **detail)


@dataclass
class ServiceOptions:
    host: str = "127.0.0.1"
    port: int = 3794
    virtual_time: bool = True  # the simulated world: t = k * tick_s
    speed: float = 1.0
    print_address: bool = False
    max_ticks: int | None = None


class Service:
    """Binds the UDP port, runs the tick loop, and shuts everything down in order."""

    def __init__(
        self,
        controller: Controller,
        hardware: Hardware,
        options: ServiceOptions,
        trace: TraceWriter | None = None,
    ) -> None:
        self.controller = controller
        self.hardware = hardware
        self.options = options
        self.trace = trace
        self.stop = asyncio.Event()
        self.signal_name: str | None = None
        self.bound: str | None = None  # "host:port" of the UDP socket once bound
        self.inbox: DatagramQueue | None = None
        self.loop_: TickLoop | None = None
        self.protocol: JausProtocol | None = None
        self.http: Any = (
            None  # optional read-only observer on this loop (ipd.observe.status_http.StatusServer)
        )
        # More observers on this loop (ipd.observe.foxglove_live.FoxgloveServer): each is started
        # and stopped with the service and handed every tick record by ``offer`` (it must not block).
        self.observers: list[Any] = []

    def _network_setup(self, sock: socket.socket, log: Any) -> None:
        """Join the JAUS multicast group when the node pulses it; say once what a bind implies."""
        host = self.options.host
        try:
            loopback = ipaddress.ip_address(host).is_loopback
        except ValueError:
            loopback = host == "localhost"
        discovery = self.controller.discovery
        if discovery is not None:
            peers = [p.text for p in discovery.config.peers]
            if loopback:
                log.info(
                    "no_multicast",
                    bind=host,
                    group=jf.MULTICAST_GROUP,
                    heartbeats_to=peers,
                    reason="a loopback bind has no multicast: heartbeats go to configured peers only",
                )
            elif discovery.config.multicast:
                try:
                    interface = socket.inet_aton("0.0.0.0" if host in ("", "0.0.0.0") else host)
                    group = socket.inet_aton(jf.MULTICAST_GROUP)
                    sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group + interface)
                    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, interface)
                    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, MULTICAST_TTL)
                    log.info("multicast", group=f"{jf.MULTICAST_GROUP}:{jf.UDP_PORT}", heartbeats_to=peers)
                except OSError as exc:
                    log.warning(
                        "multicast_failed", group=jf.MULTICAST_GROUP, error=str(exc), heartbeats_to=peers
                    )
        if not loopback and self.controller.allow is None:
            log.warning(
                "no_allow_list",
                bind=host,
                reason="anyone on this network may take control and drive the robot; set [jaus] allow",
            )

    def _record(self, line: dict[str, Any]) -> None:
        """The trace's sink: the tick line with the datagrams dropped before it (``inbound_dropped``)."""
        assert self.trace is not None and self.inbox is not None
        self.trace.write(self.inbox.annotate(line))

    async def _stop_http(self) -> None:
        """A start that failed: stop what already listens (the status page, the observers)."""
        if self.http is not None:
            with contextlib.suppress(Exception):
                await self.http.stop()
        for observer in self.observers:
            with contextlib.suppress(Exception):
                await observer.stop()

    def _on_signal(self, name: str) -> None:
        self.signal_name = name
        self.stop.set()

    async def run(self) -> TickStats:
        log = structlog.get_logger("ipd")
        loop = asyncio.get_running_loop()
        tick = TickLoop(
            self.controller,
            self.hardware,
            tick_s=self.controller.profile.tick_s,
            virtual_time=self.options.virtual_time,
            speed=self.options.speed,
            record=_fan_out([self._record] if self.trace else [], [o.offer for o in self.observers]),
            log=(events := EventLog()),
        )
        self.loop_ = tick
        http = await self.http.start() if self.http is not None else None
        observed = {o.name: await o.start() for o in self.observers}
        preparer = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="ipd-prepare")
        inbox = self.inbox = DatagramQueue(
            tick.now,
            screen=self.controller.screen,
            prepare=self.controller.preparation,
            defer=off_the_tick(loop, preparer),
        )
        tick.drain = inbox.drain
        try:
            transport, protocol = await loop.create_datagram_endpoint(
                lambda: JausProtocol(inbox), local_addr=(self.options.host, self.options.port)
            )
        except OSError as exc:
            await self._stop_http()
            where = f"{self.options.host}:{self.options.port}"
            raise StartError(f"cannot bind {where}: {exc.strerror or exc}") from None
        if self.trace is not None:  # only now: a start that fails leaves no file behind
            try:
                self.trace.notify = self.trace.notify or trace_notice
                self.trace.open()
            except OSError as exc:
                transport.close()
                await self._stop_http()
                raise StartError(f"--record {self.trace.path}: {exc.strerror or exc}") from None
        self.protocol = protocol
        sock = transport.get_extra_info("socket")
        with contextlib.suppress(OSError, AttributeError):  # absorb bursts between ticks (capped by rmem_max)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        tick.send = protocol.send
        self._network_setup(sock, log)
        bound = self.bound = peer_text(transport.get_extra_info("sockname"))
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, self._on_signal, sig.name)
        log.info("listening", bind=bound, node=str(self.controller.node.ipd), speed=self.options.speed)
        if self.options.print_address:
            print(json.dumps({"bound": bound, **({"http": http} if http else {}), **observed}), flush=True)
        reason = "shutdown"
        try:
            stats = await tick.run(self.stop, self.options.max_ticks)
            if self.signal_name:
                reason = self.signal_name
            elif not self.controller.shut_down:
                reason = "max_ticks"
        except Exception as exc:  # a bug must still stop the robot
            reason = f"crash: {type(exc).__name__}: {exc}"
            log.error("crash", error=repr(exc))
            raise
        finally:
            tick.stop_robot()
            events.flush()
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
            transport.close()
            preparer.shutdown(wait=False, cancel_futures=True)
            if self.trace is not None:
                # The STOP written on the way out is not a tick (the controller did not compute it,
                # replay could not reproduce it): the end line says it was sent.
                end = {"kind": "end", "t": tick.t, "reason": reason, "ticks": tick.k}
                # Datagrams dropped after the last tick are counted here, so none is missing.
                self.trace.write(inbox.annotate({**end, "stop_sent": command_to_json(STOP)}))
                self.trace.close()
            with contextlib.suppress(Exception):
                self.hardware.close()
            if self.http is not None:
                await self.http.stop()
            for observer in self.observers:
                with contextlib.suppress(Exception):
                    await observer.stop()
            summary = tick.stats.summary()
            summary.pop("histogram")
            if self.trace is not None:
                summary["trace"] = {"error": self.trace.error, "lines_dropped": self.trace.lines_dropped}
            log.info(
                "stopped",
                reason=reason,
                queue_overflow=inbox.overflow,
                dropped_before_tick=dict(inbox.junk),
                send_errors=protocol.send_errors,
                counters=dict(self.controller.counters),
                **summary,
            )
        return stats
