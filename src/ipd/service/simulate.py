"""Run one whole behaviour (stair ascent or descent) in the simulated stair world.

The loop is the service's tick, on virtual time: ``frame = robot.read(t)``; ``p =
perception.update(frame)``; ``cmd = runner.tick(p)``; ``robot.write(cmd, t)``; ``t = k * tick_s``.
The tree sees only Percepts; ground truth is read for the summary alone. An optional ``observer``
is called once a tick with a ``SimTick`` (trace recording hooks in there).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from py_trees.common import Status

from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams


@dataclass(frozen=True, slots=True)
class SimTick:
    """What one tick saw and did, for observers."""

    k: int
    t: float
    frame: SensorFrame
    percepts: Any
    command: ActuatorCommand
    runner: Any
    robot: Any


Observer = Callable[[SimTick], None]

SETTLE_S = 1.0
"""After the tree ends, STOP is written this long before the truth is read (the lag runs out)."""


def default_max_time_s(params: StairParams) -> float:
    return 120.0 + 15.0 * params.steps


def run_behavior(
    direction: str,
    params: StairParams,
    *,
    profile: PlatformProfile = ANDROS,
    seed: int = 0,
    controller: str = "predictive",
    disturbances: Sequence[Any] = (),
    noise: Any = None,
    start_offset_in: float | None = None,
    start_heading_deg: float | None = None,
    max_time_s: float | None = None,
    observer: Observer | None = None,
    namespace: str = "sim",
    world: str = "kinematic",
    stair_options: Any = None,
) -> dict[str, Any]:
    """Run ``direction`` ("ascend" / "descend") on the flight ``params`` in ``world`` ("kinematic" or
    "physics", ``ipd.hardware.sim.make_world``; ``stair_options`` shape the physics world's flight);
    return the summary dict."""
    from ipd.core.perception import Perception
    from ipd.hardware.sim import make_world
    from ipd.trees.builders import tree_for
    from ipd.trees.runner import BehaviorRunner

    robot_kw: dict[str, Any] = {"profile": profile, "seed": seed, "disturbances": tuple(disturbances)}
    if start_offset_in is not None:
        robot_kw["start_offset_in"] = start_offset_in
    if start_heading_deg is not None:
        robot_kw["start_heading_deg"] = start_heading_deg
    if noise is not None:
        robot_kw["noise"] = noise
    robot = make_world(world, params, direction, options=stair_options, **robot_kw)
    perception = Perception(profile)  # the profile's counter (docs/stair_counter.md)
    perception.reset(direction, params)
    runner = BehaviorRunner(tree_for(direction, params, profile, controller), profile, namespace)
    limit = default_max_time_s(params) if max_time_s is None else max_time_s
    max_ticks = math.ceil(limit * profile.tick_hz)
    k, t = 0, 0.0
    max_skew = 0.0
    p = None
    timed_out = False
    cmd = STOP  # the drive in force while the next frame is read: Perception's drive hint
    while not runner.finished:
        if k >= max_ticks:
            timed_out = True
            runner.halt()
            break
        frame = robot.read(t)
        p = perception.update(frame, (cmd.linear_x_pct > 0) - (cmd.linear_x_pct < 0), cmd.linear_x_pct)
        cmd = runner.tick(p)
        robot.write(cmd, t)
        if runner.stage >= 1:  # the skew the guard is there for: after the opening alignment
            max_skew = max(max_skew, abs(robot.truth.skew_deg))
        if observer is not None:
            observer(SimTick(k, t, frame, p, cmd, runner, robot))
        k += 1
        t = k / profile.tick_hz
    settle_end = k + round(SETTLE_S * profile.tick_hz)
    while k < settle_end:
        robot.read(t)
        robot.write(STOP, t)
        k += 1
        t = k / profile.tick_hz
    truth = robot.truth
    ok = runner.status is Status.SUCCESS and not timed_out
    return {
        "direction": direction,
        "world": world,
        "controller": controller,
        "seed": seed,
        "result": "SUCCESS" if ok else "FAILURE",
        "reason": "timeout" if timed_out else failure_reason(runner),
        "protocol": runner.protocol,
        "stage": runner.stage,
        "stage_name": runner.stage_name,
        **world_summary(params, profile, truth, max_skew),
        "steps_counted": None if p is None else int(p.step_count),
        "sim_time_s": round(t, 3),
        "ticks": k,
    }


def world_summary(params: StairParams, profile: PlatformProfile, truth: Any, max_skew: float) -> dict:
    """The stairs and the simulator's ground truth at the end of a run: the part of the ``ipd sim``
    summary that ``run_behavior`` and the recorded run (``ipd.service.recording``) share."""
    return {
        "stair_length_in": round(params.length_in, 3),
        "pitch_deg": round(params.pitch_deg, 3),
        "critical_length_in": round(profile.critical_length_in, 3),
        "steps": params.steps,
        "steps_true": int(truth.nosings_passed),
        "final_heading_error_deg": round(truth.skew_deg, 3),
        "max_skew_deg": round(max_skew, 3),
        "hazards": [{"kind": h.kind, "t": round(h.t, 3), "detail": h.detail} for h in truth.hazards],
        "on_landing": truth.on_landing,
        "on_floor": truth.on_floor,
        "left_stairs": truth.left_stairs,
        "final_pitch_deg": round(truth.pitch_deg, 3),
        "front_flipper_deg": round(truth.front_flipper_deg, 3),
        "rear_flipper_deg": round(truth.rear_flipper_deg, 3),
    }


def failure_reason(runner: Any) -> str:
    """The feedback of the deepest failed node ("" on success)."""
    if runner.status is not Status.FAILURE:
        return ""
    failed = [r for r in runner.snapshot() if r["status"] == "FAILURE" and r["feedback"]]
    return failed[-1]["feedback"] if failed else "failed"
