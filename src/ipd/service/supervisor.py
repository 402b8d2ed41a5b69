"""The behaviour supervisor: what the robot is doing, started, ticked, halted and how it ended.

It owns the running behaviour (one tree of ``ipd.service.behaviours``: aux actuators, ascend,
descend), the operator's tele-operation wrench while the IPD is idle, and the outcome of the last
behaviour. It handles the commands that change them (Set Behavior, Set Auxiliary Actuators, Set
Wrench Effort and the lifecycle commands of RA 3.3) and builds the reports that describe them
(Report Behavior, Report Auxiliary Actuators). The controller registers those on its endpoint and
calls :meth:`decide` once a tick.

Readings taken (README, Service section):

* A behaviour starts with a fresh signal chain (filters and stair counter, as ``ipd sim`` starts
  one), so state from a long idle spell does not leak into its count.
* A duplicated Set Behavior (same behaviour, same parameters, while it runs) is accepted and
  ignored: a retried datagram must not restart the climb and zero its count.
* The wrench lapses ``profile.teleop_timeout_s`` after the last Set Wrench Effort, so an OCU that
  goes silent stops the robot.
* Report Behavior X: parameters 1-3 and 5 echo the running behaviour's, parameter 4 carries the
  steps counted so far, parameter 6 the protocol stage number (both unused by the command, thesis
  table 3-6); presence vector 0 when behaviour X is not running.
* :attr:`last_outcome` says how the last behaviour ended: ``SUCCESS``, ``FAILURE`` (with the node
  that failed, or the sensor fault), ``EMERGENCY`` (Set Emergency) or ``STOPPED`` (by the operator:
  Standby, Reset, Shutdown, or a new command replacing it). ``last_result`` (in the trace) keeps
  only behaviours that completed on their own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import jaus_codec as jc
from ipd.core.frames import STOP, ActuatorCommand
from ipd.core.profile import PlatformProfile
from ipd.core.stair_geometry import InvalidStairs, StairParams
from ipd.service.behaviours import (
    AUX_ACTUATORS,
    AUX_BITS,
    BEHAVIOURS,
    BY_BEHAVIOR,
    FRONT_AUX,
    REAR_AUX,
    STAIR_PARAMETERS,
    BehaviourKind,
)
from ipd.service.endpoint import Request
from ipd.service.lifecycle import Lifecycle
from ipd.service.node import IPD, PRIMITIVE_DRIVER
from ipd.trees.explain import failure_cause
from ipd.trees.runner import BehaviorRunner, TreeRecorder, set_up

_BEHAVIOR_REPORT_PV = 0b111111  # Report Behavior parameters 1-6
# The warm-up's targets (Supervisor._warm_up): any would do. Both tracks to 0 deg; IBC 1011.5.2's
# steepest commercial flight (7 in rise, 11 in run), 12 risers, as ``ipd run`` simulates by default.
_WARM_UP_AUX = (0.0, 0.0)
_WARM_UP_FLIGHT = StairParams(7.0, 11.0, 12, 0.0)
_PRESENT_AUX = (FRONT_AUX, REAR_AUX)
_DEFINED = ", ".join(f"{n} = {b.name}" for n, b in BY_BEHAVIOR.items())
# How a behaviour ends when the lifecycle leaves its state for a reason other than completing.
_HALT_OUTCOME = {
    "set_emergency": ("EMERGENCY", "Set Emergency"),
    "standby": ("STOPPED", "Standby"),
    "reset": ("STOPPED", "Reset"),
    "shutdown": ("STOPPED", "Shutdown"),
}


@dataclass
class RunningBehaviour:
    behaviour: BehaviourKind
    runner: BehaviorRunner
    params: dict[str, Any] = field(default_factory=dict)
    recorder: TreeRecorder | None = None  # the trace's view of the tree

    @property
    def kind(self) -> str:
        return self.behaviour.kind


class Supervisor:
    """Start, tick, halt and report the running behaviour; hold the tele-operation wrench."""

    def __init__(
        self,
        profile: PlatformProfile,
        halt_controller: str,
        namespace: str,
        event: Callable[..., None],
        fresh_perception: Callable[[str, Any], None],
        steps_counted: Callable[[], int],
    ) -> None:
        """``event`` is the controller's event sink; ``fresh_perception(mode)`` restarts its signal
        chain for a behaviour that counts steps; ``steps_counted()`` is the tick's step count."""
        self.profile = profile
        self.halt_controller = halt_controller
        self.namespace = namespace
        self.event = event
        self.fresh_perception = fresh_perception
        self.steps_counted = steps_counted
        self.lifecycle = Lifecycle(on_halt=self._halted, on_change=self._state_changed)
        # Every tree builder is imported here, at service start: a behaviour's start never imports.
        self._builders = {b.kind: b.tree_builder() for b in BEHAVIOURS}
        self._warm_up()
        self.running: RunningBehaviour | None = None
        self.aux_commanded: dict[int, float] = {}  # aux k -> radians, last commanded
        self.teleop = STOP  # the operator's wrench while the IPD is idle
        self._teleop_until = -math.inf  # the wrench lapses after this (profile.teleop_timeout_s)
        self.last_result: dict[str, Any] | None = None  # the last behaviour that completed (traced)
        self.last_outcome: dict[str, Any] | None = None  # the last behaviour that ended, however
        # The last behaviour's tree as it ended (kind, snapshot rows), kept until the next one starts,
        # so a status page still shows which node finished or failed. Observed, never steers.
        self.last_tree: tuple[str, list[dict[str, Any]]] | None = None
        self.ended: tuple[Any, str, list[Any]] | None = None  # a tree halted this tick, as recorded
        self._t = 0.0
        self._cause: tuple[str, str | None] | None = None  # why the next halt happens
        self._last_steps: int | None = None
        self._last_stage: Any = None

    def _warm_up(self) -> None:
        """Build and set up each behaviour's tree once, never ticked, and drop it: the first Set
        Behavior then finds the builders' and py_trees' code run once and the blackboard clients of
        every node whose name does not depend on the flight registered (``blackboard_client``); only
        the clients of the waits timed from the flight are new. Setup writes no blackboard value."""
        for behaviour in BEHAVIOURS:
            target = _WARM_UP_AUX if behaviour.behavior is None else _WARM_UP_FLIGHT
            root = self._builders[behaviour.kind](target, self.profile, self.halt_controller)
            set_up(root, self.namespace)

    # ------------------------------------------------------------------------------------ the tick
    def begin(self, t: float) -> None:
        self._t = t
        self.ended = None

    def decide(self, percepts: Any) -> ActuatorCommand:
        """This tick's command: the running tree's, the tele-operation wrench when idle, else STOP."""
        lc = self.lifecycle
        running = self.running
        if lc.running is not None and running is not None:
            command = running.runner.tick(percepts)
            self._watch_progress(running)
            status = running.runner.status.name
            if status in ("SUCCESS", "FAILURE"):
                steps = self.steps_counted()
                self.last_result = {"behaviour": running.kind, "result": status, "steps": steps, "t": self._t}
                self.event("complete", behaviour=running.kind, result=status, steps=steps)
                self._fire("complete", status, None)  # leaving Executing halts the tree: STOP this tick
                return STOP
            return command.clamped()
        if lc.idle:
            if self._t > self._teleop_until and not self.teleop.is_stop:
                self.event("teleop_timeout", after_s=self.profile.teleop_timeout_s)
                self.teleop = STOP
            return self.teleop
        return STOP

    def fail(self, devices: list[str]) -> None:
        """A sensor past its timeout or a device fault: to Failure, the robot stopped this tick."""
        if self.lifecycle.may("fail"):
            self.event("failure", reason="sensor", devices=devices)
            self._fire("fail", "FAILURE", f"sensor fault: {', '.join(devices)}")
            self.teleop = STOP

    # ------------------------------------------------------------------------ start, halt, outcome
    def _fire(self, trigger: str, result: str, reason: str | None) -> bool:
        """Fire a lifecycle trigger, saying how a behaviour it halts ends."""
        self._cause = (result, reason)
        try:
            return self.lifecycle.fire(trigger)
        finally:
            self._cause = None

    def start(self, behaviour: BehaviourKind, target: Any, params: dict[str, Any]) -> None:
        """Build ``behaviour``'s tree for ``target`` and run it, replacing whatever runs (the
        lifecycle halts it on exit)."""
        root = self._builders[behaviour.kind](target, self.profile, self.halt_controller)
        self.teleop = STOP
        self._fire(behaviour.execute, "STOPPED", f"replaced by {behaviour.trigger.__name__}")
        if behaviour.perception_mode is not None:
            self.fresh_perception(behaviour.perception_mode, target)
        runner = BehaviorRunner(root, self.profile, self.namespace)
        self.last_tree = None
        self.running = RunningBehaviour(behaviour, runner, params, TreeRecorder(runner))
        self._last_steps, self._last_stage = None, None
        self.event("start", behaviour=behaviour.kind, params=params)

    def _halted(self, leaving: str) -> None:
        """Lifecycle hook: every exit from Executing halts the running tree cleanly."""
        running = self.running
        if running is None:
            return
        recorder = running.recorder
        if recorder is not None:  # the trace shows the tree as it ended (which node failed, ...)
            self.ended = (recorder, *recorder.observe())
        rows = running.runner.snapshot()
        self.last_tree = (running.kind, rows)
        result, reason = self._cause or ("STOPPED", None)
        if result == "FAILURE" and reason is None:
            reason = _failed_node(rows)
        self.last_outcome = {
            "behaviour": running.kind,
            "name": running.behaviour.name,
            "result": result,
            "reason": reason,
            "steps": self.steps_counted(),
            "t": self._t,
        }
        running.runner.halt()
        self.event("halted", behaviour=running.kind, leaving=leaving)
        self.running = None

    def _watch_progress(self, running: RunningBehaviour) -> None:
        runner = running.runner
        stage = (runner.stage, runner.stage_name)
        if stage != self._last_stage:
            self._last_stage = stage
            self.event("stage", behaviour=running.kind, stage=stage[0], name=stage[1])
        if running.behaviour.behavior is not None:  # the stair behaviours count steps
            steps = self.steps_counted()
            if self._last_steps is not None and steps != self._last_steps:
                self.event("step", count=steps, delta=steps - self._last_steps)
            self._last_steps = steps

    def _state_changed(self, previous: str, state: str, trigger: str) -> None:
        self.event("state", previous=previous, state=state, trigger=trigger)

    # ------------------------------------------------------------------------------------ commands
    def lifecycle_command(self, trigger: str) -> str | None:
        """Standby, Resume, Reset, Shutdown, Set/Clear Emergency: the transition, or why not."""
        if trigger == "set_emergency" and self.lifecycle.top == "Emergency":
            return None  # already stopped: accepted, nothing to do
        result, reason = _HALT_OUTCOME.get(trigger, ("STOPPED", trigger))
        if self._fire(trigger, result, reason):
            if trigger != "resume":
                self.teleop = STOP
            return None
        return f"not allowed in state {self.lifecycle.state}"

    def set_wrench(self, request: Request) -> str | None:
        if request.component != PRIMITIVE_DRIVER:
            return "Set Wrench Effort goes to the Primitive Driver (33)"
        if self.lifecycle.running is not None:
            return f"the IPD owns the wrench while {self.lifecycle.running} runs"
        if not self.lifecycle.idle:
            return f"not allowed in state {self.lifecycle.state}"
        m = request.message
        self._teleop_until = self._t + self.profile.teleop_timeout_s
        held = self.teleop
        self.teleop = ActuatorCommand(
            linear_x_pct=m.propulsive_linear_x if m.propulsive_linear_x is not None else held.linear_x_pct,
            rotational_z_pct=(
                m.propulsive_rotational_z if m.propulsive_rotational_z is not None else held.rotational_z_pct
            ),
        ).clamped()
        return None

    def set_aux(self, request: Request) -> str | None:
        if request.component != IPD:
            return "Set Auxiliary Actuators goes to the IPD (99)"
        m = request.message
        pv = m.presence_vector or 0
        absent = [k for k in AUX_BITS if k not in _PRESENT_AUX and pv & AUX_BITS[k]]
        if absent:
            return f"aux actuator {absent[0]} is not present on this platform (5 = front, 6 = rear)"
        targets: dict[int, float] = {}
        p = self.profile
        for k in _PRESENT_AUX:
            value = getattr(m, f"aux_actuator_{k}")
            if pv & AUX_BITS[k] and value is not None:
                deg = math.degrees(value)
                if not p.flipper_min_deg <= deg <= p.flipper_max_deg:
                    span = f"{p.flipper_min_deg:g}..{p.flipper_max_deg:g}"
                    return f"aux actuator {k}: {deg:.1f} deg is outside {span}"
                targets[k] = value
        if not targets:
            return "no aux actuator 5 or 6 given"
        if self.lifecycle.top != "Ready":
            return f"not allowed in state {self.lifecycle.state}"
        front = math.degrees(targets[FRONT_AUX]) if FRONT_AUX in targets else None
        rear = math.degrees(targets[REAR_AUX]) if REAR_AUX in targets else None
        self.start(AUX_ACTUATORS, (front, rear), {"front_deg": front, "rear_deg": rear})
        self.aux_commanded.update(targets)
        return None

    def set_behavior(self, request: Request) -> str | None:
        if request.component != IPD:
            return "Set Behavior goes to the IPD (99)"
        m = request.message
        target = stair_target(m)
        if isinstance(target, str):
            return target
        behaviour, params = target
        rise, run, steps, heading = m.parameter_1, m.parameter_2, m.parameter_3, m.parameter_5
        if self.lifecycle.top != "Ready":
            return f"not allowed in state {self.lifecycle.state}"
        echo = {"parameter_1": rise, "parameter_2": run, "parameter_3": steps, "parameter_5": heading}
        running = self.running
        if running is not None and running.behaviour is behaviour and running.params == echo:
            self.event("duplicate", behaviour=behaviour.kind, params=echo)
            return None
        self.start(behaviour, params, echo)
        return None

    # ------------------------------------------------------------------------------------- reports
    def report_aux(self, component: int, presence_vector: int | None) -> jc.Message:
        """Report Auxiliary Actuators: the last commanded angle of each aux actuator asked for."""
        wanted = 0xFFFFFFFF if presence_vector is None else presence_vector
        given = [k for k in self.aux_commanded if wanted & AUX_BITS[k]]
        values = {f"aux_actuator_{k}": self.aux_commanded[k] for k in given}
        return jc.ReportAuxiliaryActuators(presence_vector=sum(AUX_BITS[k] for k in given), **values)

    def report_behavior(self, component: int, presence_vector: int | None, behavior: int) -> jc.Message:
        wanted = 0xFFFFFFFF if presence_vector is None else presence_vector
        running = self.running
        if running is None or running.behaviour.behavior != behavior:
            return jc.ReportBehavior(behavior=behavior, presence_vector=0)
        p = running.params
        values = {
            "parameter_1": p["parameter_1"],
            "parameter_2": p["parameter_2"],
            "parameter_3": p["parameter_3"],
            "parameter_4": max(0, self.steps_counted()),
            "parameter_5": p["parameter_5"],
            "parameter_6": float(running.runner.stage or 0),
        }
        pv = _BEHAVIOR_REPORT_PV & wanted
        present = {k: v for k, v in values.items() if pv & (1 << (int(k.rsplit("_", 1)[1]) - 1))}
        return jc.ReportBehavior(behavior=behavior, presence_vector=pv, **present)


def stair_target(m: jc.SetBehavior) -> tuple[BehaviourKind, StairParams] | str:
    """The behaviour and the flight a Set Behavior asks for, or why it cannot be run."""
    behaviour = BY_BEHAVIOR.get(m.behavior)
    if behaviour is None:
        return f"behaviour {m.behavior} is not defined on this platform ({_DEFINED})"
    pv = m.presence_vector or 0
    missing = [k for k in STAIR_PARAMETERS if not pv & (1 << (k - 1)) or getattr(m, f"parameter_{k}") is None]
    if missing:
        return f"parameter {missing[0]} is required (1 rise in, 2 run in, 3 steps, 5 heading deg)"
    try:
        params = StairParams.checked(
            m.parameter_1, m.parameter_2, m.parameter_3, m.parameter_5, whole_inches=True
        )
    except InvalidStairs as exc:
        return str(exc)
    return behaviour, params


def _failed_node(rows: list[dict[str, Any]]) -> str | None:
    """The node whose failure made the tree fail (``ipd.trees.explain``), with its feedback."""
    row = failure_cause(rows)
    if row is None:
        return None
    feedback = row.get("feedback")
    return f"{row.get('name')}: {feedback}" if feedback else str(row.get("name"))
