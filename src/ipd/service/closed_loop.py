"""The one closed loop: a whole behaviour through the whole controller, over any ``Hardware``.

:func:`run_closed_loop` is what ``ipd sim``, ``ipd campaign``, ``ipd sim --record`` and the raw-log
replay run, and what a team with its own simulator or a hardware-in-the-loop bench calls
(docs/closed_loop.md). It is the service's own tick, :class:`~ipd.service.tickloop.TickLoop`, on a
virtual clock, driving :meth:`~ipd.service.controller.Controller.step`, with a scripted operator in
place of the network: Request Component Control on the first tick, then Set Behavior (thesis table
3-6) as a JAUS datagram once the IPD is Ready. So a run is exactly what the service does, message
path included, and its trace (docs/trace_format.md) replays with ``ipd replay``.

Set Behavior carries the rise and run as whole inches (unsigned integers, thesis table 3-4): the
controller is commanded with the stairs rounded to the nearest inch, as an operator with a tape
measure would type them, while the world keeps its true geometry. The summary is built from the
controller's outputs (the tick records: stage, protocol, events, the tree as it ended) and, when a
``truth`` callback is given, the world's ground truth after each tick.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import jaus_codec as jc
from ipd.core.perception import Percepts
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.hardware.base import Hardware
from ipd.service.behaviours import BY_DIRECTION, set_behavior_message
from ipd.service.controller import Controller, Inbound, TickResult
from ipd.service.node import IPD
from ipd.service.tickloop import TickLoop
from ipd.service.trace import TraceWriter, TreeView
from ipd.trees.explain import failure_cause
from jaus_codec import Address

OCU_ADDRESS = Address(2, 1, 40, 1)  # a System Commander (RA 3.3 ID 40), as ``ipd send`` uses
OCU_PEER = "127.0.0.1:0"  # nobody listens: replies are only recorded

SETTLE_S = 1.0
"""After the behaviour ends, the loop ticks this long before the truth is read: the Andros link's
0.2 s lag and the last 5 Hz command (thesis 2.2) run out, so the robot is at rest."""


def default_max_time_s(params: StairParams) -> float:
    """The time limit of a run: two minutes to align and approach, and 15 s a step (a slow
    protocol-2 step with a skew correction takes about 8 s in the simulated world)."""
    return 120.0 + 15.0 * params.steps


class ClosedLoopError(ValueError):
    """A behaviour or stairs the scripted operator cannot command (Set Behavior cannot carry them)."""


def whole_inches(x: float) -> int:
    """``x`` inches rounded to the nearest whole inch (halves up), as Set Behavior carries it."""
    return math.floor(x + 0.5)


def commanded_stairs(params: StairParams) -> StairParams:
    """The stairs as the controller is told them: rise and run in whole inches (thesis table 3-4)."""
    return StairParams(
        float(whole_inches(params.rise_in)),
        float(whole_inches(params.run_in)),
        params.steps,
        params.heading_deg,
    )


class ScriptedOcu:
    """The datagrams an operator would send: take control at once, command the behaviour once the
    IPD is Ready (and ``start_after_s`` has passed), Set Emergency when asked to stop.

    Used as the tick loop's ``drain``: it is asked once a tick, before the controller steps.
    """

    def __init__(
        self,
        controller: Controller,
        behavior: jc.Message,
        t_of: Callable[[], float],
        start_after_s: float = 0.0,
    ) -> None:
        self.controller = controller
        self.behavior = behavior
        self.t_of = t_of  # () -> the tick's controller time
        self.start_after_s = start_after_s
        self.destination = controller.node.address(IPD)
        self.control_sent = False
        self.behavior_sent = False
        self.stop_due = False
        self.sequence = 0

    def _datagram(self, message: jc.Message) -> Inbound:
        self.sequence += 1
        data = jc.encode(
            message, destination=self.destination, source=OCU_ADDRESS, sequence_number=self.sequence
        )
        return Inbound(self.t_of(), data, OCU_PEER, "raw")

    def stop(self) -> None:
        """Send Set Emergency on the next tick (the run's time limit: the robot stops that tick)."""
        self.stop_due = True

    def drain(self) -> list[Inbound]:
        if self.stop_due:
            self.stop_due = False
            return [self._datagram(jc.SetEmergency())]
        if not self.control_sent:
            self.control_sent = True
            return [self._datagram(jc.RequestComponentControl(authority_code=0))]
        ready = self.controller.state.startswith("Ready") and self.t_of() >= self.start_after_s
        if not self.behavior_sent and ready:
            self.behavior_sent = True
            return [self._datagram(self.behavior)]
        return []


def trace_header(
    profile: PlatformProfile = ANDROS,
    controller: str = "predictive",
    address: Address | None = None,
    **world: Any,
) -> dict[str, Any]:
    """The trace header fields ``ipd run`` writes, so replay builds the same Controller; ``world``
    adds what describes the run (``hardware``, ``stairs``, ``seed``, ...)."""
    return {
        "profile": profile.name,
        "tick_s": profile.tick_s,
        "address": str(address or Address(1, 1, IPD, 1)),
        "controller": controller,
        "virtual_time": True,
        "status_outcome": True,  # Report Component Status carries the last outcome (Controller)
        **world,
    }


class WorldTruth(Protocol):
    """What the summary reads of a world's ground truth (``ipd.hardware.sim.GroundTruth`` has it):
    never shown to the controller."""

    @property
    def nosings_passed(self) -> int: ...
    @property
    def skew_deg(self) -> float: ...
    @property
    def hazards(self) -> Sequence[Any]: ...  # each with kind, t, detail
    @property
    def on_landing(self) -> bool: ...
    @property
    def on_floor(self) -> bool: ...
    @property
    def left_stairs(self) -> bool: ...
    @property
    def pitch_deg(self) -> float: ...
    @property
    def front_flipper_deg(self) -> float: ...
    @property
    def rear_flipper_deg(self) -> float: ...


@dataclass(frozen=True, slots=True)
class ClosedLoopTick:
    """What one tick did, for an ``on_tick`` observer: the controller's result, its percepts and the
    world's truth after the tick (None without a ``truth`` callback)."""

    k: int
    t: float
    result: TickResult
    percepts: Percepts | None
    truth: WorldTruth | None
    controller: Controller


class ClosedLoopRun(NamedTuple):
    summary: dict[str, Any]
    trace: str | None  # the trace file written, if any


TraceSink = TraceWriter | str | os.PathLike[str] | Callable[[dict[str, Any]], None] | None


def world_summary(
    params: StairParams, profile: PlatformProfile, truth: WorldTruth | None, max_skew: float | None
) -> dict[str, Any]:
    """The stairs and the world's ground truth at the end of a run (``None`` where there is no truth)."""
    out: dict[str, Any] = {
        "stair_length_in": round(params.length_in, 3),
        "pitch_deg": round(params.pitch_deg, 3),
        "critical_length_in": round(profile.critical_length_in, 3),
        "steps": params.steps,
    }
    if truth is None:
        keys = ("steps_true", "final_heading_error_deg", "max_skew_deg", "hazards", "on_landing", "on_floor")
        keys += ("left_stairs", "final_pitch_deg", "front_flipper_deg", "rear_flipper_deg")
        return out | dict.fromkeys(keys)
    return out | {
        "steps_true": int(truth.nosings_passed),
        "final_heading_error_deg": round(truth.skew_deg, 3),
        "max_skew_deg": round(max_skew or 0.0, 3),
        "hazards": [{"kind": h.kind, "t": round(h.t, 3), "detail": h.detail} for h in truth.hazards],
        "on_landing": truth.on_landing,
        "on_floor": truth.on_floor,
        "left_stairs": truth.left_stairs,
        "final_pitch_deg": round(truth.pitch_deg, 3),
        "front_flipper_deg": round(truth.front_flipper_deg, 3),
        "rear_flipper_deg": round(truth.rear_flipper_deg, 3),
    }


def failure_reason(rows: Sequence[Mapping[str, Any]]) -> str:
    """The feedback of the node whose failure made the tree fail (``ipd.trees.explain``), else its
    name ("failed" if the tree did not fail)."""
    row = failure_cause(rows)
    if row is None:
        return "failed"
    return str(row.get("feedback") or row.get("name"))


class _Outcome:
    """The behaviour's course, read from the controller's tick records alone."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.tree = TreeView()
        self.ended: str | None = None  # complete | refused | halted | timeout
        self.result: str | None = None
        self.reason = ""
        self.protocol: int | None = None
        self.stage: int | None = None
        self.stage_name: str | None = None
        self.steps: int | None = None
        self.max_skew: float | None = None

    def update(self, record: dict[str, Any], truth: WorldTruth | None) -> None:
        nodes = record.get("tree_nodes")
        if nodes is not None:
            self.tree.start(nodes)
        self.tree.tick(record)
        if record.get("behaviour") == self.kind:
            self.protocol, self.stage = record["protocol"], record["stage"]
            self.stage_name = record["stage_name"]
            percepts = record.get("percepts")
            if percepts is not None:
                self.steps = int(percepts["step_count"])
            # The skew the guard is there for: after the opening alignment (stage 0).
            if truth is not None and (self.stage or 0) >= 1:
                self.max_skew = max(self.max_skew or 0.0, abs(truth.skew_deg))
        if self.ended is not None:
            return
        for event in record.get("events", ()):
            kind = event["event"]
            if kind == "complete" and event.get("behaviour") == self.kind:
                self.ended, self.result, self.steps = "complete", event["result"], event["steps"]
                self.reason = "" if self.result == "SUCCESS" else failure_reason(self.tree.rows())
            elif kind == "refused" and event.get("message") == "SetBehavior":
                self.ended, self.result, self.reason = "refused", "FAILURE", f"refused: {event.get('reason')}"
            elif kind == "halted" and event.get("behaviour") == self.kind:
                self.ended, self.result = "halted", "FAILURE"
                self.reason = f"halted on leaving {event.get('leaving')} (state {record.get('state')})"
            else:
                continue
            return

    def time_out(self) -> None:
        """The time limit: what happens after (the operator's emergency stop) is not the outcome."""
        self.ended, self.result, self.reason = "timeout", "FAILURE", "timeout"


def run_closed_loop(
    hardware: Hardware,
    stairs: StairParams,
    behavior: str,
    *,
    profile: PlatformProfile = ANDROS,
    controller: str = "predictive",
    seed: int | None = None,
    start_after_s: float = 0.0,
    clock: Callable[[int], float] | None = None,
    max_time_s: float | None = None,
    max_ticks: int | None = None,
    settle_s: float = SETTLE_S,
    truth: Callable[[], WorldTruth] | None = None,
    trace: TraceSink = None,
    header: Mapping[str, Any] | None = None,
    on_tick: Callable[[ClosedLoopTick], None] | None = None,
) -> ClosedLoopRun:
    """Run ``behavior`` ("ascend" / "descend") on ``stairs`` over ``hardware``, through the controller.

    * ``hardware``: anything with ``read(t) -> SensorFrame``, ``write(command, t)``, ``close()``
      (``ipd.hardware.base.Hardware``); it is not closed here.
    * ``stairs``: the true flight; the controller is commanded with :func:`commanded_stairs`.
    * ``profile``, ``controller``: the platform profile and the halt controller of the trees.
    * ``seed``: the seed the world was built with, reported in the summary (the controller has no
      randomness).
    * ``start_after_s``: Set Behavior is sent on the first tick at or after this time the IPD is Ready.
    * ``clock``: tick index -> controller time; default ``k * profile.tick_s`` (virtual time).
    * ``max_time_s``: the time limit (default :func:`default_max_time_s`): at it, the operator
      sends Set Emergency, the robot stops, and the result is "timeout". ``max_ticks``: at most this
      many ticks in all (a log that ends), with no settling after.
    * ``settle_s``: ticks to run after the behaviour ends before the truth is read.
    * ``truth``: called after every tick, returns the world's ground truth (:class:`WorldTruth`);
      without it the summary's world keys are None.
    * ``trace``: a file path (a trace is written there), a ``TraceWriter`` (written, not closed), or a
      callable taking each line; ``header`` adds fields to the header of a trace written to a path.
    * ``on_tick``: called after every tick with a :class:`ClosedLoopTick`.

    Returns the summary (the ``ipd sim --json`` keys) and the trace path.
    """
    if behavior not in BY_DIRECTION:
        raise ClosedLoopError(f"behaviour must be ascend or descend, not {behavior!r}")
    entry = BY_DIRECTION[behavior]
    assert entry.behavior is not None  # BY_DIRECTION holds the Set Behavior kinds only
    try:
        message = set_behavior_message(entry.behavior, commanded_stairs(stairs))
    except ValueError as exc:
        raise ClosedLoopError(f"Set Behavior cannot carry these stairs: {exc}") from None
    kind = entry.kind
    ctrl = Controller(profile, halt_controller=controller)
    writer: TraceWriter | None = None
    path: str | None = None
    record: Callable[[dict[str, Any]], None] | None
    if isinstance(trace, TraceWriter):
        record, path = trace.write, str(trace.path)
    elif isinstance(trace, (str, os.PathLike)):
        world_fields = {"behaviour": behavior, **(header or {})}
        head = trace_header(profile, controller, ctrl.node.address(IPD), **world_fields)
        writer = TraceWriter(trace, header=head, max_bytes=0)
        record, path = writer.write, str(trace)
    else:
        record = trace
    loop = TickLoop(ctrl, hardware, tick_s=profile.tick_s, record=record)
    ocu = ScriptedOcu(ctrl, message, lambda: loop.t, start_after_s)
    loop.drain = ocu.drain
    time_of = clock or (lambda k: k * profile.tick_s)
    limit = default_max_time_s(stairs) if max_time_s is None else max_time_s
    settle = round(settle_s * profile.tick_hz)
    outcome = _Outcome(kind)
    done_at: int | None = None  # the tick the behaviour ended (or timed out) on
    world: WorldTruth | None = None
    end = "max_ticks"
    try:
        while max_ticks is None or loop.k < max_ticks:
            if done_at is not None and loop.k >= done_at + settle:
                break
            t = time_of(loop.k)
            if done_at is None and t >= limit:
                ocu.stop()
                outcome.time_out()
                done_at = loop.k
            result = loop.tick(t)
            world = truth() if truth is not None else None
            outcome.update(result.record, world)
            if on_tick is not None:
                on_tick(ClosedLoopTick(loop.k - 1, t, result, ctrl.percepts, world, ctrl))
            if done_at is None and outcome.ended is not None:
                done_at = loop.k
        end = outcome.ended or end
    except Exception as exc:
        end = f"crash: {type(exc).__name__}: {exc}"
        raise
    finally:
        if record is not None:
            record({"kind": "end", "t": loop.t, "reason": end, "ticks": loop.k})
        if writer is not None:
            writer.close()
    ok = outcome.result == "SUCCESS"
    commanded = commanded_stairs(stairs)
    summary = {
        "direction": behavior,
        "controller": controller,
        "seed": seed,
        "result": "SUCCESS" if ok else "FAILURE",
        "reason": outcome.reason if outcome.ended else "ran out of ticks",
        "protocol": outcome.protocol,
        "stage": outcome.stage,
        "stage_name": outcome.stage_name,
        **world_summary(stairs, profile, world, outcome.max_skew),
        "steps_counted": outcome.steps,
        "sim_time_s": round(loop.t + profile.tick_s, 3) if loop.k else 0.0,
        "ticks": loop.k,
        "commanded": {
            "rise_in": commanded.rise_in,
            "run_in": commanded.run_in,
            "steps": commanded.steps,
            "heading_deg": commanded.heading_deg,
        },
    }
    return ClosedLoopRun(summary, path)
