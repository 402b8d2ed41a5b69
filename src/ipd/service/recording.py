"""``ipd sim --record FILE``: a simulated behaviour with its trace written to a file.

There is no separate recorded loop: :func:`run_recorded` is :func:`ipd.service.simulate.run_behavior`
with a trace path, the closed loop of ``ipd.service.closed_loop`` (the service's own tick on virtual
time, the scripted operator sending Request Component Control and Set Behavior as JAUS datagrams). The
trace is in the format the service writes (docs/trace_format.md), so ``ipd replay``, ``ipd dot`` and
``ipd plot`` take it unchanged.
"""

from __future__ import annotations

import os
from typing import Any

import jaus_codec as jc
from ipd.core.stair_geometry import StairParams
from ipd.service.behaviours import BY_DIRECTION
from ipd.service.behaviours import set_behavior_message as behaviour_message
from ipd.service.closed_loop import ClosedLoopError, ScriptedOcu, commanded_stairs, trace_header
from ipd.service.controller import Controller
from ipd.service.node import IPD
from ipd.service.simulate import run_behavior

__all__ = ["RecordingError", "ScriptedOcu", "controller_header", "run_recorded", "set_behavior_message"]

RecordingError = ClosedLoopError
"""A behaviour the scripted operator cannot command (kept under its old name for callers)."""


def run_recorded(
    direction: str, params: StairParams, path: str | os.PathLike[str] | None, **kwargs: Any
) -> dict[str, Any]:
    """:func:`~ipd.service.simulate.run_behavior` writing a trace to ``path`` (None: no file);
    the summary carries ``trace``, the file written (None without one)."""
    summary = run_behavior(direction, params, trace=path, **kwargs)
    summary.setdefault("trace", None)
    return summary


# The operator side of a recorded run, for callers that tick the loop themselves (``ipd sim
# --foxglove`` runs it on the real-time deadline): the closed loop's own pieces.
def controller_header(controller: Controller, **world: Any) -> dict[str, Any]:
    """The trace header fields ``ipd run`` writes, so replay builds the same Controller."""
    return trace_header(controller.profile, controller.halt_controller, controller.node.address(IPD), **world)


def set_behavior_message(direction: str, params: StairParams) -> jc.SetBehavior:
    """Set Behavior for ``direction`` on ``params``, rise and run in whole inches (thesis table 3-4)."""
    if direction not in BY_DIRECTION:
        raise RecordingError(f"behaviour must be ascend or descend, not {direction!r}")
    number = BY_DIRECTION[direction].behavior
    assert number is not None
    try:
        return behaviour_message(number, commanded_stairs(params))
    except ValueError as exc:
        raise RecordingError(f"Set Behavior cannot carry these stairs: {exc}") from None
