"""A whole simulated behaviour driven through the :class:`~ipd.service.controller.Controller`,
recorded as a trace (``ipd sim --record FILE``).

``ipd sim`` ticks a tree directly; a service trace comes from the Controller. To give a simulated run
the very trace format the service writes (``docs/trace_format.md``), so that ``ipd replay``, ``ipd dot``
and ``ipd plot`` take it unchanged, this module runs the service's own tick (``TickLoop.tick_once``) on
virtual time against a :class:`~ipd.hardware.sim.SimulatedRobot`, with a scripted OCU in place of the
network: Request Component Control at t = 0, then Set Behavior (thesis table 3-6) on the first tick
the IPD is Ready. The run ends when the behaviour completes (plus ``SETTLE_S`` of idle ticks, as
``ipd sim`` does) or at the time limit.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import jaus_codec as jc
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.service.controller import Controller, Inbound
from ipd.service.node import IPD
from ipd.service.simulate import SETTLE_S, default_max_time_s, world_summary
from ipd.service.tickloop import TickLoop
from ipd.service.trace import TraceWriter
from jaus_codec import Address

OCU_ADDRESS = Address(2, 1, 40, 1)  # a System Commander (RA 3.3 ID 40), as ``ipd send`` uses
OCU_PEER = "127.0.0.1:0"  # nobody listens: replies are only recorded
BEHAVIOR_NUMBER = {"ascend": 1, "descend": 2}
_SET_BEHAVIOR_PV = 0b10111  # parameters 1, 2, 3 and 5 (thesis table 3-6)


class RecordingError(ValueError):
    """Stairs a Set Behavior message cannot carry."""


def set_behavior_message(direction: str, params: StairParams) -> jc.SetBehavior:
    """Set Behavior 1 (ascend) or 2 (descend) for ``params``.

    Parameters 1 and 2 are unsigned integers on the wire (thesis table 3-4), so rise and run must
    be whole inches; the heading (parameter 5) is a float.
    """
    if direction not in BEHAVIOR_NUMBER:
        raise RecordingError(f"behaviour must be ascend or descend, not {direction!r}")
    for name, value in (("rise", params.rise_in), ("run", params.run_in)):
        if value != int(value):
            raise RecordingError(
                f"{name} {value:g} in: Set Behavior carries whole inches (thesis table 3-4), so a "
                "recorded run needs an integer rise and run"
            )
    return jc.SetBehavior(
        behavior=BEHAVIOR_NUMBER[direction],
        presence_vector=_SET_BEHAVIOR_PV,
        parameter_1=int(params.rise_in),
        parameter_2=int(params.run_in),
        parameter_3=int(params.steps),
        parameter_5=float(params.heading_deg),
    )


class ScriptedOcu:
    """The datagrams an operator would send: take control at once, command the behaviour once Ready.

    Used as the tick loop's ``drain``: it is asked once a tick, before the controller steps.
    """

    def __init__(self, controller: Controller, behavior: jc.Message, t_of: Any) -> None:
        self.controller = controller
        self.behavior = behavior
        self.t_of = t_of  # () -> the tick's controller time
        self.destination = controller.node.address(IPD)
        self.control_sent = False
        self.behavior_sent = False
        self.sequence = 0

    def _datagram(self, message: jc.Message) -> Inbound:
        self.sequence += 1
        data = jc.encode(
            message, destination=self.destination, source=OCU_ADDRESS, sequence_number=self.sequence
        )
        return Inbound(self.t_of(), data, OCU_PEER, "raw")

    def drain(self) -> list[Inbound]:
        if not self.control_sent:
            self.control_sent = True
            return [self._datagram(jc.RequestComponentControl(authority_code=0))]
        if not self.behavior_sent and self.controller.state.startswith("Ready"):
            self.behavior_sent = True
            return [self._datagram(self.behavior)]
        return []


def controller_header(controller: Controller, **world: Any) -> dict[str, Any]:
    """The trace header fields ``ipd run`` writes, so replay builds the same Controller."""
    return {
        "profile": controller.profile.name,
        "tick_s": controller.profile.tick_s,
        "address": str(controller.node.address(IPD)),
        "controller": controller.halt_controller,
        "virtual_time": True,
        **world,
    }


def run_recorded(
    direction: str,
    params: StairParams,
    path: str | os.PathLike[str] | None,
    *,
    profile: PlatformProfile = ANDROS,
    seed: int = 0,
    controller: str = "predictive",
    disturbances: Sequence[Any] = (),
    noise: Any = None,
    start_offset_in: float | None = None,
    start_heading_deg: float | None = None,
    max_time_s: float | None = None,
    world: str = "kinematic",
    stair_options: Any = None,
) -> dict[str, Any]:
    """Run ``direction`` on ``params`` through the Controller, writing a trace to ``path`` (None: no
    file); return a summary with the keys of :func:`ipd.service.simulate.run_behavior` plus ``trace``."""
    from ipd.hardware.sim import make_world
    from ipd.service.simulate import failure_reason

    message = set_behavior_message(direction, params)
    robot_kw: dict[str, Any] = {"profile": profile, "seed": seed, "disturbances": tuple(disturbances)}
    if start_offset_in is not None:
        robot_kw["start_offset_in"] = start_offset_in
    if start_heading_deg is not None:
        robot_kw["start_heading_deg"] = start_heading_deg
    if noise is not None:
        robot_kw["noise"] = noise
    robot = make_world(world, params, direction, options=stair_options, **robot_kw)
    ctrl = Controller(profile, halt_controller=controller)
    world = {
        "hardware": "sim",
        "world": world,
        "source": "ipd sim --record",
        "behaviour": direction,
        "stairs": {"rise_in": params.rise_in, "run_in": params.run_in, "steps": params.steps},
        "stair_heading_deg": params.heading_deg,
        "start": "bottom" if direction == "ascend" else "top",
        "seed": seed,
    }
    writer = TraceWriter(path, header=controller_header(ctrl, **world), max_bytes=0) if path else None
    loop = TickLoop(ctrl, robot, tick_s=profile.tick_s, record=writer.write if writer else None)
    ocu = ScriptedOcu(ctrl, message, lambda: loop.t)
    loop.drain = ocu.drain

    limit = default_max_time_s(params) if max_time_s is None else max_time_s
    max_ticks = math.ceil(limit * profile.tick_hz)
    settle = round(SETTLE_S * profile.tick_hz)
    k, done_at, max_skew, reason = 0, None, 0.0, "timeout"
    last_runner = None
    try:
        while k < max_ticks and (done_at is None or k < done_at + settle):
            if ctrl.running is not None:
                last_runner = ctrl.running.runner
            loop.k, loop.t = k, k / profile.tick_hz
            loop.tick_once(loop.t)
            max_skew = max(max_skew, abs(robot.truth.skew_deg))
            if done_at is None and ocu.behavior_sent and ctrl.last_result is not None:
                done_at, reason = k + 1, "complete"
            k += 1
    finally:
        if writer is not None:
            writer.write({"kind": "end", "t": loop.t, "reason": reason, "ticks": k})
            writer.close()

    truth = robot.truth
    result = ctrl.last_result or {}
    ok = result.get("result") == "SUCCESS"
    why = (
        "timeout" if reason == "timeout" else (failure_reason(last_runner) if last_runner and not ok else "")
    )
    return {
        "direction": direction,
        "world": world,
        "controller": controller,
        "seed": seed,
        "result": "SUCCESS" if ok else "FAILURE",
        "reason": why,
        "protocol": getattr(last_runner, "protocol", None),
        "stage": getattr(last_runner, "stage", None),
        "stage_name": getattr(last_runner, "stage_name", None),
        **world_summary(params, profile, truth, max_skew),
        "steps_counted": result.get("steps"),
        "sim_time_s": round(loop.t, 3),
        "ticks": k,
        "trace": None if path is None else str(path),
    }
