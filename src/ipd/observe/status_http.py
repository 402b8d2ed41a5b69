"""The live status page of ``ipd run``: ``/status``, ``/tree.dot``, ``/tree.svg``, ``/metrics`` and ``/``.

An observer, never a participant: every answer is computed at request time from what the service
already keeps (the controller's lifecycle, running tree, percepts and counters; the runner's
:class:`~ipd.service.tickloop.TickStats`; the UDP queue's counts). Handlers run on the service's own asyncio
loop between two ticks, so they read a consistent tick without locks and never run mid-tick; the one
slow step, Graphviz's ``dot`` for ``/tree.svg``, runs in a worker thread so the 20 Hz deadline loop
(thesis 2.3.1: the IR sensors are polled at 20 Hz) is never held up by it.

HTTP is aiohttp, the metrics are prometheus_client's text exposition; this module only maps the
service's numbers onto them.
"""

from __future__ import annotations

import asyncio
import html
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Protocol

import structlog
from aiohttp import web
from prometheus_client import CollectorRegistry, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, HistogramMetricFamily

from ipd.observe.dot import GraphvizMissing, legend_title, render, tree_dot
from ipd.service.behaviours import display_name
from ipd.service.hostport import host_port_text

DEFAULT_HTTP = "127.0.0.1:8080"
PAGE_REFRESH_MS = 500
# Controller counters that mean "a datagram or message was dropped", as the label of ipd_dropped_total.
DROP_REASONS = ("malformed", "unroutable", "unknown", "unsupported", "errors")
# Commands the service refuses before the tick (``Controller.screen``): counted as refused.
UNAUTHORISED = ("not_allowed", "not_in_control")


# ------------------------------------------------------------------------------------------- sources
@dataclass
class MetricsSnapshot:
    """The numbers ``/metrics`` exposes, as one read of the service."""

    bucket_bounds_s: Sequence[float] = ()  # upper bounds, +Inf implied
    bucket_counts: Sequence[int] = ()  # per bucket (not cumulative), one more than the bounds
    duration_sum_s: float = 0.0
    ticks: int = 0
    overruns: int = 0
    late_ticks: int = 0
    datagrams_in: int = 0
    refused: int = 0
    dropped: dict[str, int] = field(default_factory=dict)  # reason -> count
    not_allowed: int = 0  # commands and control requests from senders off the [jaus] allow list
    trace_lines_dropped: int = 0  # trace lines not written since a write error stopped recording


class StatusSource(Protocol):
    """What the status page reads; the service implements it with :class:`ServiceStatus`."""

    def status(self) -> dict[str, Any]: ...

    def tree_snapshot(self) -> list[dict[str, Any]]: ...

    def metrics(self) -> MetricsSnapshot: ...


def plain(value: Any) -> Any:
    """A JSON-safe copy: dataclasses to dicts, tuples to lists, non-finite floats to None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in fields(value)}
    if hasattr(value, "name") and hasattr(value, "value"):  # enums (py_trees Status)
        return str(value.name)
    return value


def _recording(trace: Any) -> dict[str, Any] | None:
    """The trace being written: its path, whether it still records, and why not."""
    if trace is None:
        return None
    return {
        "path": str(trace.path),
        "recording": trace.recording,
        "error": trace.error,
        "lines_dropped": trace.lines_dropped,
    }


class ServiceStatus:
    """:class:`StatusSource` over a running :class:`ipd.service.server.Service` (read-only)."""

    def __init__(self, service: Any) -> None:
        self.service = service

    def _runner(self) -> Any:
        running = self.service.controller.running
        return running.runner if running is not None else None

    def tree_snapshot(self) -> list[dict[str, Any]]:
        """The running tree; once it has ended, the tree as it ended, until the next one starts."""
        runner = self._runner()
        if runner is not None:
            return plain(runner.snapshot())
        last = self.service.controller.last_tree
        return plain(last[1]) if last is not None else []

    def status(self) -> dict[str, Any]:
        c = self.service.controller
        tick = self.service.loop_
        inbox = getattr(self.service.protocol, "inbox", None)
        running = c.running
        runner = self._runner()
        p = c.percepts
        counters = dict(sorted(c.counters.items()))
        counters["datagrams_received"] = inbox.received if inbox is not None else 0
        counters["queue_overflow"] = inbox.overflow if inbox is not None else 0
        for reason, n in sorted(getattr(inbox, "junk", {}).items()):
            counters[f"{reason}_before_tick"] = n
        stats = tick.stats if tick is not None else None
        return plain(
            {
                "t": tick.t if tick is not None else 0.0,
                "tick": tick.k if tick is not None else 0,
                "state": c.state,
                "status_code": c.lifecycle.status_code,
                "behaviour": running.kind if running else None,
                "behaviour_name": display_name(running.kind) if running else None,
                "parameters": running.params if running else None,
                "protocol": getattr(runner, "protocol", None) if runner else None,
                "stage": getattr(runner, "stage", None) if runner else None,
                "stage_name": getattr(runner, "stage_name", None) if runner else None,
                "tree_status": runner.status if runner else None,
                "step_count": p.step_count if p is not None else None,
                "heading_deg": p.heading_deg if p is not None else None,
                "pitch_deg": p.pitch_deg if p is not None else None,
                "flippers": {
                    "front_deg": p.track_front_deg if p is not None else None,
                    "rear_deg": p.track_rear_deg if p is not None else None,
                },
                "aux_commanded_deg": {str(k): math.degrees(v) for k, v in sorted(c.aux_commanded.items())},
                "stale": list(p.stale) if p is not None else [],
                "last_result": c.last_result,
                "last_outcome": c.last_outcome,
                "last_refusal": c.last_refusal,
                "counters": counters,
                "runner": {
                    "ticks": stats.ticks if stats else 0,
                    "overruns": stats.overruns if stats else 0,
                    "late_ticks": stats.late_ticks if stats else 0,
                },
                "tree": runner.snapshot() if runner else self.tree_snapshot(),
                "tree_finished": runner is None and c.last_tree is not None,
                "recording": _recording(getattr(self.service, "trace", None)),
                "jaus_bound": getattr(self.service, "bound", None),  # so an OCU knows whose page this is
            }
        )

    def metrics(self) -> MetricsSnapshot:
        from ipd.service.tickloop import BUCKETS_S

        c = self.service.controller
        tick = self.service.loop_
        inbox = getattr(self.service.protocol, "inbox", None)
        trace = getattr(self.service, "trace", None)
        junk = getattr(inbox, "junk", {})  # dropped before the tick (malformed ... not_in_control)
        dropped = {
            reason: int(c.counters.get(reason, 0)) + int(junk.get(reason, 0)) for reason in DROP_REASONS
        }
        dropped["queue_overflow"] = inbox.overflow if inbox is not None else 0
        if tick is None:
            return MetricsSnapshot(BUCKETS_S, [0] * (len(BUCKETS_S) + 1), dropped=dropped)
        s = tick.stats
        return MetricsSnapshot(
            bucket_bounds_s=BUCKETS_S,
            bucket_counts=list(s.bucket_counts),
            duration_sum_s=s.duration_sum_s,
            ticks=s.ticks,
            overruns=s.overruns,
            late_ticks=s.late_ticks,
            datagrams_in=inbox.received if inbox is not None else 0,
            # Refused in the tick, and screened out before it (not allowed, not in control).
            refused=int(c.counters.get("refused", 0)) + sum(int(junk.get(r, 0)) for r in UNAUTHORISED),
            not_allowed=int(c.counters.get("not_allowed", 0)) + int(junk.get("not_allowed", 0)),
            dropped=dropped,
            trace_lines_dropped=trace.lines_dropped if trace is not None else 0,
        )


# ------------------------------------------------------------------------------------------- metrics
class ServiceCollector:
    """A prometheus_client collector that reads a :class:`MetricsSnapshot` at scrape time."""

    def __init__(self, source: StatusSource) -> None:
        self.source = source

    def collect(self) -> Iterator[Any]:
        m = self.source.metrics()
        histogram = HistogramMetricFamily(
            "ipd_tick_duration_seconds", "Compute time of one 20 Hz tick (read, step, write, record)"
        )
        cumulative, buckets = 0, []
        for bound, count in zip([*map(str, m.bucket_bounds_s), "+Inf"], m.bucket_counts, strict=False):
            cumulative += count
            buckets.append((bound, float(cumulative)))
        histogram.add_metric([], buckets, sum_value=m.duration_sum_s)
        yield histogram
        yield CounterMetricFamily(
            "ipd_tick_overruns", "Ticks whose compute took longer than the period", m.overruns
        )
        yield CounterMetricFamily(
            "ipd_late_ticks", "Ticks that started more than a period late", m.late_ticks
        )
        yield CounterMetricFamily("ipd_datagrams_in", "UDP datagrams received by the node", m.datagrams_in)
        yield CounterMetricFamily(
            "ipd_refused", "Commands refused (not in control, bad parameters, state)", m.refused
        )
        yield CounterMetricFamily(
            "ipd_not_allowed",
            "Commands and control requests refused: the sender is not on the [jaus] allow list",
            m.not_allowed,
        )
        dropped = CounterMetricFamily(
            "ipd_dropped", "Datagrams and messages dropped, by reason", labels=["reason"]
        )
        for reason, count in sorted(m.dropped.items()):
            dropped.add_metric([reason], count)
        yield dropped
        yield GaugeMetricFamily("ipd_ticks", "Ticks run since start", m.ticks)
        yield CounterMetricFamily(
            "ipd_trace_lines_dropped",
            "Trace lines not written because a write error (a full disk) stopped recording",
            m.trace_lines_dropped,
        )


# ---------------------------------------------------------------------------------------------- page
_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>ipd: live status</title>
<style>
 body {{ font-family: Helvetica, Arial, sans-serif; margin: 1em; color: #222; }}
 table {{ border-collapse: collapse; margin-bottom: 1em; }}
 td, th {{ padding: 2px 10px 2px 0; text-align: left; }}
 th {{ color: #666; font-weight: normal; }}
 #tree svg {{ max-width: 100%; height: auto; }}
 #error {{ color: #b00; }}
</style></head>
<body>
<h1>ipd &mdash; component 99</h1>
<table>
 <tr><th>state</th><td id="state">{state}</td><th>tick</th><td id="tick">{tick}</td></tr>
 <tr><th>behaviour</th><td id="behaviour">{behaviour}</td><th>stage</th><td id="stage">{stage}</td></tr>
 <tr><th>steps counted</th><td id="steps">{steps}</td><th>heading</th><td id="heading">{heading}</td></tr>
 <tr><th>front flipper</th><td id="front">{front}</td><th>rear flipper</th><td id="rear">{rear}</td></tr>
</table>
<div id="error"></div>
<div id="tree">{tree}</div>
<p><a href="/status">/status</a> &middot; <a href="/tree.dot">/tree.dot</a> &middot;
<a href="/tree.svg">/tree.svg</a> &middot; <a href="/metrics">/metrics</a></p>
<script>
const fmt = (v, unit) =>
  (v === null || v === undefined) ? "-" : (typeof v === "number" ? v.toFixed(1) + unit : v);
async function refresh() {{
  try {{
    const s = await (await fetch("/status", {{cache: "no-store"}})).json();
    document.getElementById("state").textContent = s.state;
    document.getElementById("tick").textContent = s.tick;
    document.getElementById("behaviour").textContent = s.behaviour_name || "-";
    document.getElementById("stage").textContent = s.stage_name ? s.stage + ": " + s.stage_name : "-";
    document.getElementById("steps").textContent = s.step_count === null ? "-" : s.step_count;
    document.getElementById("heading").textContent = fmt(s.heading_deg, " deg");
    document.getElementById("front").textContent = fmt(s.flippers.front_deg, " deg");
    document.getElementById("rear").textContent = fmt(s.flippers.rear_deg, " deg");
    const t = await fetch("/tree.svg", {{cache: "no-store"}});
    const text = await t.text();
    const at = text.indexOf("<svg");
    document.getElementById("tree").innerHTML = t.ok && at >= 0 ? text.slice(at) : "<pre>" + text + "</pre>";
    document.getElementById("error").textContent = "";
  }} catch (e) {{
    document.getElementById("error").textContent = "service unreachable: " + e;
  }}
}}
setInterval(refresh, {refresh_ms});
</script>
</body></html>
"""


def _deg(value: Any) -> str:
    return "-" if value is None else f"{float(value):.1f} deg"


def page_html(status: dict[str, Any], tree: str, refresh_ms: int = PAGE_REFRESH_MS) -> str:
    """The page with the state of ``status`` and ``tree`` (svg markup, or escaped text) filled in."""
    stage = f"{status.get('stage')}: {status['stage_name']}" if status.get("stage_name") else "-"
    steps = status.get("step_count")
    e = html.escape
    return _PAGE.format(
        state=e(str(status.get("state", "-"))),
        tick=e(str(status.get("tick", "-"))),
        behaviour=e(str(status.get("behaviour_name") or "-")),
        stage=e(stage),
        steps="-" if steps is None else e(str(steps)),
        heading=_deg(status.get("heading_deg")),
        front=_deg((status.get("flippers") or {}).get("front_deg")),
        rear=_deg((status.get("flippers") or {}).get("rear_deg")),
        tree=tree,
        refresh_ms=int(refresh_ms),
    )


# -------------------------------------------------------------------------------------------- server
class StatusServer:
    """The aiohttp application over a :class:`StatusSource`, started on the caller's event loop.

    ``required=False`` (the default address of ``ipd run``): a port already taken is logged as a
    warning and the service runs on without its page, since observing must never stop the robot's
    controller; ``required=True`` (an address the operator gave) raises :class:`StatusBindError`.
    """

    def __init__(
        self,
        source: StatusSource,
        host: str = "127.0.0.1",
        port: int = 8080,
        *,
        required: bool = False,
        refresh_ms: int = PAGE_REFRESH_MS,
    ) -> None:
        self.source = source
        self.host = host
        self.port = port
        self.required = required
        self.refresh_ms = refresh_ms
        self.registry = CollectorRegistry(auto_describe=False)
        self.registry.register(ServiceCollector(source))  # type: ignore[arg-type]
        self.app = web.Application()
        self.app.add_routes(
            [
                web.get("/", self.index),
                web.get("/status", self.status),
                web.get("/tree.dot", self.tree_dot),
                web.get("/tree.svg", self.tree_svg),
                web.get("/metrics", self.metrics),
            ]
        )
        self._runner: web.AppRunner | None = None
        self._render_lock = asyncio.Lock()
        self._svg_cache: tuple[str, bytes] | None = None
        self.bound: str | None = None

    # -- lifecycle ------------------------------------------------------------------------------------
    async def start(self) -> str | None:
        """Bind and serve; the bound "host:port", or None when an optional port could not be had."""
        log = structlog.get_logger("ipd")
        runner = web.AppRunner(self.app, access_log=None, shutdown_timeout=1.0)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        try:
            await site.start()
        except OSError as exc:
            await runner.cleanup()
            if self.required:
                raise StatusBindError(
                    f"--http {self.host}:{self.port}: cannot bind: {exc.strerror or exc}"
                ) from None
            log.warning(
                "status_http_unavailable", bind=f"{self.host}:{self.port}", error=exc.strerror or str(exc)
            )
            return None
        self._runner = runner
        addresses = runner.addresses
        host, port = addresses[0][:2] if addresses else (self.host, self.port)
        self.bound = host_port_text(host, port)
        log.info("status_http", bind=self.bound)
        return self.bound

    async def stop(self) -> None:
        if self._runner is not None:
            runner, self._runner = self._runner, None
            await runner.cleanup()

    # -- the tree -------------------------------------------------------------------------------------
    def dot_text(self, status: dict[str, Any] | None = None) -> str:
        status = status if status is not None else self.source.status()
        title_line = {**status, "percepts": {"step_count": status.get("step_count")}}
        return tree_dot(self.source.tree_snapshot(), title=legend_title(title_line))

    async def svg(self) -> bytes:
        """The tree as svg; the dot run in a worker thread, one at a time, reused while unchanged."""
        text = self.dot_text()
        async with self._render_lock:
            if self._svg_cache is not None and self._svg_cache[0] == text:
                return self._svg_cache[1]
            data = await asyncio.get_running_loop().run_in_executor(None, render, text, "svg")
            self._svg_cache = (text, data)
            return data

    # -- handlers -------------------------------------------------------------------------------------
    async def status(self, request: web.Request) -> web.Response:
        return web.Response(
            text=json.dumps(self.source.status()), content_type="application/json", headers=_NO_CACHE
        )

    async def tree_dot(self, request: web.Request) -> web.Response:
        return web.Response(text=self.dot_text(), content_type="text/vnd.graphviz", headers=_NO_CACHE)

    async def tree_svg(self, request: web.Request) -> web.Response:
        try:
            data = await self.svg()
        except GraphvizMissing as exc:
            return web.Response(status=503, text=str(exc), headers=_NO_CACHE)
        except RuntimeError as exc:
            return web.Response(status=500, text=str(exc), headers=_NO_CACHE)
        return web.Response(body=data, content_type="image/svg+xml", headers=_NO_CACHE)

    async def metrics(self, request: web.Request) -> web.Response:
        body = generate_latest(self.registry)
        return web.Response(
            body=body, headers={**_NO_CACHE, "Content-Type": "text/plain; version=0.0.4; charset=utf-8"}
        )

    async def index(self, request: web.Request) -> web.Response:
        status = self.source.status()
        try:
            data = await self.svg()
            text = data.decode("utf-8")
            tree = text[text.find("<svg") :] if "<svg" in text else html.escape(text)
        except (GraphvizMissing, RuntimeError) as exc:
            tree = f"<pre>{html.escape(str(exc))}\n\n{html.escape(self.dot_text(status))}</pre>"
        return web.Response(
            text=page_html(status, tree, self.refresh_ms), content_type="text/html", headers=_NO_CACHE
        )


_NO_CACHE = {"Cache-Control": "no-store"}


class StatusBindError(OSError):
    """The status page's address, given explicitly, could not be bound."""
