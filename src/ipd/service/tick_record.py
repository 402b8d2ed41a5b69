"""The trace's tick line (docs/trace_format.md, version 2), built in this one place.

A tick line is the tick's inputs (``tick``, ``t``, the raw ``frame``, the ``inbound`` datagrams), what
the controller made of them (:func:`controller_fields`: state, tree, percepts, counters, events) and
its outputs (``command``, ``outbound``). The controller builds its fields with
:func:`controller_fields`; the tick loop writes :func:`tick_line`; replay compares a recorded line with
:func:`outputs` of the re-executed tick, so what is written and what is compared cannot drift apart.
Everything here runs every tick: field by field from known types, no reflection.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from ipd.core.frames import ActuatorCommand, SensorFrame
from ipd.core.perception import Percepts
from ipd.service.trace import command_to_json, frame_to_json
from ipd.trees.runner import BehaviorRunner, TreeRecorder

if TYPE_CHECKING:  # the controller imports this module
    from ipd.service.controller import Inbound, Outbound

TRACE_DIGITS = 4
"""Derived floats in the trace (percepts) are rounded to this many decimals: 1e-4 in or deg, far
below the resolution of the 8-bit ADCs behind them (thesis 2.3.1-2.3.2). The raw frame stays exact."""
_SCALE = 10.0**TRACE_DIGITS


class StepResult(Protocol):
    """What ``Controller.step`` returns (``ipd.service.controller.TickResult``)."""

    command: ActuatorCommand
    outbox: Sequence[Outbound]
    record: dict[str, Any]


def derived(x: float | None) -> float | None:
    """A derived float as the trace holds it: rounded; None for missing or non-finite."""
    if x is None or x - x != 0:  # None, inf or nan
        return None
    return round(x * _SCALE) / _SCALE  # twice as fast as round(x, 4), same shortest repr


def percepts_json(p: Percepts | None) -> dict[str, Any] | None:
    """``Percepts`` field by field: ``t`` exact, derived floats rounded."""
    if p is None:
        return None
    d = derived
    return {
        "t": p.t,
        "heading_deg": d(p.heading_deg),
        "pitch_deg": d(p.pitch_deg),
        "track_front_deg": d(p.track_front_deg),
        "track_rear_deg": d(p.track_rear_deg),
        "ir_front_in": d(p.ir_front_in),
        "ir_rear_in": d(p.ir_rear_in),
        "d2_front": d(p.d2_front),
        "d2_rear": d(p.d2_rear),
        "step_count": p.step_count,
        "step_event": p.step_event,
        "end_of_world": p.end_of_world,
        "stale": list(p.stale),
    }


def inbound_json(item: Inbound) -> dict[str, Any]:
    return {"t": item.t_received, "peer": item.peer, "framing": item.framing, "hex": item.data.hex()}


def outbound_json(item: Outbound) -> dict[str, Any]:
    return {"peer": item.peer, "framing": item.framing, "hex": item.data.hex()}


def controller_fields(
    *,
    state: str,
    status_code: int,
    behaviour: str | None,
    params: dict[str, Any] | None,
    runner: BehaviorRunner | None,
    recorder: TreeRecorder | None,
    ended: tuple[TreeRecorder, str, list[Any]] | None,
    percepts: Percepts | None,
    teleop: ActuatorCommand,
    controllers: Iterable[tuple[str, Any]],
    last_result: dict[str, Any] | None,
    counters: Mapping[str, int],
    events: list[dict[str, Any]],
) -> dict[str, Any]:
    """The controller's part of a tick line: ``state`` ... ``events``.

    ``runner``/``recorder``: the running tree (None when idle); ``ended``: a tree that completed or
    was halted this tick, as its recorder observed it last (the trace shows which node failed);
    ``controllers``: (component ID, controller address or None) pairs. A tree's structure goes in
    ``tree_nodes`` on its first tick (the trace writer makes it a ``tree`` line)."""
    record: dict[str, Any]
    if runner is not None and recorder is not None:
        statuses, changes = recorder.observe()
        record = {
            "state": state,
            "status_code": status_code,
            "behaviour": behaviour,
            "params": params,
            "protocol": runner.protocol,
            "stage": runner.stage,
            "stage_name": runner.stage_name,
            "tree_status": runner.status.name,
            "tree": statuses,
            "tree_changes": changes,
        }
    else:
        record = {
            "state": state,
            "status_code": status_code,
            "behaviour": None,
            "params": None,
            "protocol": None,
            "stage": None,
            "stage_name": None,
            "tree_status": None,
        }
        if ended is not None:  # halted or complete this tick: the tree as it ended
            recorder, statuses, changes = ended
            record["tree"], record["tree_changes"] = statuses, changes
        else:
            recorder = None
            record["tree"], record["tree_changes"] = None, []
    if recorder is not None and not recorder.announced:
        recorder.announced = True
        record["tree_nodes"] = recorder.structure
    record["percepts"] = percepts_json(percepts)
    record["teleop"] = command_to_json(teleop)
    record["controllers"] = {key: str(c) if c else None for key, c in controllers}
    record["last_result"] = last_result
    record["counters"] = dict(sorted(counters.items()))
    record["events"] = events
    return record


def outputs(result: StepResult) -> dict[str, Any]:
    """The outputs of one tick in the trace's shape: the controller's fields, ``command``,
    ``outbound`` (what replay compares)."""
    return {
        **result.record,
        "command": command_to_json(result.command),
        "outbound": [outbound_json(o) for o in result.outbox],
    }


def tick_line(
    tick: int, t: float, frame: SensorFrame, inbox: Sequence[Inbound], result: StepResult
) -> dict[str, Any]:
    """The whole tick line: the inputs replay feeds back, then :func:`outputs`."""
    return {
        "tick": tick,
        "t": t,
        "frame": frame_to_json(frame),
        "inbound": [inbound_json(i) for i in inbox],
        **outputs(result),
    }
