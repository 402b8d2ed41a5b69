"""The controller: everything that decides, as one pure, deterministic step per tick.

``Controller.step(t, frame, inbox)`` takes the tick's time, its raw sensor frame and the raw JAUS
datagrams received since the last tick, and returns the actuator command, the datagrams to send and
the trace record. It does no I/O and reads no clock, so replay (``ipd replay``) re-executes a
recorded run with this same code and gets the same outputs, tick for tick.

One step (ARCHITECTURE.md, "One tick"; thesis fig. 3-2):

1. decode every datagram (malformed ones are counted and dropped), route it by destination to the
   IPD (99), the Primitive Driver (33) or the Global Pose Sensor (38), gate commands on component
   control (``ipd.service.authority``), and apply commands in arrival order - between ticks, never mid-tick;
   queries are answered at the end of the step, so replies describe this tick;
2. perception (filters, stair counter, end of world) over the frame;
3. safety: a sensor past its profile timeout or a device fault stops the robot this tick and sends
   the IPD to Failure; Initialize moves to Ready once every sensor is healthy;
4. the lifecycle decides what runs: the running tree (aux actuators, ascend, descend) is ticked;
   idle in Ready, the operator's Set Wrench Effort (tele-operation) passes through; in every other
   state the command is STOP;
5. replies, and periodic service-connection reports due at ``t``.

Readings taken (documented in the README's Service section):

* Set Emergency is accepted from any source, needs no control, and applies at the start of the
  next tick (so that tick outputs STOP). The node has one lifecycle: core lifecycle messages to any
  hosted component act on it, and all three report its status.
* A command whose header asks for ACK/NAK (ack_nak = 1) is echoed back with ack_nak = 3 (accepted)
  or 2 (refused); refusals are also events in the trace and log lines.
* Report Behavior X: parameters 1-3 and 5 echo the running behaviour's, parameter 4 carries the
  steps counted so far, parameter 6 the protocol stage number (both unused by the command, thesis
  table 3-6); presence vector 0 when behaviour X is not running.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import jaus_codec as jc
from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.core.perception import Perception, drive_sign
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import StairParams
from ipd.service.authority import ComponentControl, ControlDecision
from ipd.service.lifecycle import Lifecycle
from ipd.service.node import GLOBAL_POSE_SENSOR, IPD, PRIMITIVE_DRIVER, Node
from ipd.service.subscriptions import ServiceConnections
from ipd.service.trace import command_to_json
from jaus_codec import Address, DecodeError, Header

ACK_NAK_REQUIRED, NAK, ACK = 1, 2, 3
SUPPORTED_BEHAVIORS = {1: "ascend", 2: "descend"}
FRONT_AUX, REAR_AUX = 5, 6  # thesis 3.2.2: aux actuator 5 = front track, 6 = rear track
_AUX_BITS = {k: 1 << (k - 1) for k in range(1, 9)}  # presence bit k-1 -> field aux_actuator_k
_BEHAVIOR_REPORT_PV = 0b111111  # parameters 1-6
_POSE_PV_ROLL, _POSE_PV_PITCH, _POSE_PV_YAW, _POSE_PV_ATT_RMS = 1 << 4, 1 << 5, 1 << 6, 1 << 7
_ATTITUDE_RMS_RAD = math.radians(1.0)  # TCM2-20 on an incline (thesis 2.3.3)
_RUNNING_CODE = {None: 0, "AuxActuators": 1, "Behavior1": 2, "Behavior2": 3}

# Reports a service connection may carry, by the component that provides them.
REPORTS: tuple[tuple[int, int], ...] = (
    (IPD, 0x4002),
    (IPD, 0x5FF1),
    (IPD, 0x5FF2),
    (IPD, 0x5FF3),
    (IPD, 0x4402),
    (GLOBAL_POSE_SENSOR, 0x4402),
    (PRIMITIVE_DRIVER, 0x4405),
)


@dataclass(frozen=True, slots=True)
class Inbound:
    """A datagram's JAUS payload as received (framing prefix removed), stamped in controller time."""

    t_received: float
    data: bytes
    peer: str  # "host:port" of the sender
    framing: str = "opc"  # "opc" | "raw": replies go back the same way


@dataclass(frozen=True, slots=True)
class Outbound:
    peer: str
    framing: str
    data: bytes  # a whole JAUS message; the transport adds the framing


@dataclass
class TickResult:
    command: ActuatorCommand
    outbox: list[Outbound]
    record: dict[str, Any]


@dataclass
class _Request:
    """A decoded, routed message and where it came from."""

    header: Header
    message: jc.Message
    component: int
    inbound: Inbound


@dataclass
class _RunningBehaviour:
    kind: str  # "AuxActuators" | "Behavior1" | "Behavior2"
    runner: Any
    params: dict[str, Any] = field(default_factory=dict)
    recorder: Any = None  # ipd.trees.runner.TreeRecorder: the trace's view of the tree


TRACE_DIGITS = 4
"""Derived floats in the trace (percepts) are rounded to this many decimals: 1e-4 in or deg, far
below the resolution of the 8-bit ADCs behind them (thesis 2.3.1-2.3.2). The raw frame stays exact."""
_SCALE = 10.0**TRACE_DIGITS


def _derived(x: float | None) -> float | None:
    """A derived float as the trace holds it: rounded; None for missing or non-finite."""
    if x is None or x - x != 0:  # None, inf or nan
        return None
    return round(x * _SCALE) / _SCALE  # twice as fast as round(x, 4), same shortest repr


def _percepts_json(p: Any) -> dict[str, Any] | None:
    """``ipd.core.perception.Percepts`` field by field (docs/trace_format.md): the tick runs this, so no
    reflection; ``t`` exact, derived floats rounded."""
    if p is None:
        return None
    d = _derived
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


def _tree_builders() -> dict[str, Callable[..., Any]]:
    from ipd.trees.builders import ascend_tree, descend_tree

    return {"Behavior1": ascend_tree, "Behavior2": descend_tree}


class Controller:
    """Component 99 and its node: pure and deterministic (time comes in as ``t``)."""

    def __init__(
        self,
        profile: PlatformProfile = ANDROS,
        address: Address | None = None,
        *,
        halt_controller: str = "predictive",
        namespace: str = "ipd",
        authority: int = 0,
    ) -> None:
        address = address or Address(1, 1, IPD, 1)
        self.profile = profile
        self.node = Node(address.subsystem, address.node, address.instance)
        self.halt_controller = halt_controller
        self.namespace = namespace
        self.lifecycle = Lifecycle(on_halt=self._halt_running, on_change=self._state_changed)
        self.control = {c: ComponentControl[Address](authority) for c in self.node.components}
        self._control_keys = [(str(c), ctl) for c, ctl in self.control.items()]  # for the record
        self.connections = ServiceConnections(profile.tick_hz, REPORTS)
        self.perception = Perception(profile)
        self.percepts: Any = None
        self.running: _RunningBehaviour | None = None
        self.aux_commanded: dict[int, float] = {}  # aux k -> radians, last commanded
        self.teleop = STOP  # the operator's wrench while the IPD is idle
        self._teleop_until = -math.inf  # the wrench lapses after this (profile.teleop_timeout_s)
        self.counters: Counter[str] = Counter()
        self.last_result: dict[str, Any] | None = None
        self._sequence = 0
        self._events: list[dict[str, Any]] = []
        self._outbox: list[Outbound] = []
        self._t = 0.0
        self._last_steps: int | None = None
        self._last_stage: Any = None
        self._command_out = STOP
        self._controller_peers: dict[int, tuple[str, str]] = {}  # component -> (peer, framing)
        self._ended: tuple[Any, str, list[Any]] | None = None  # a tree halted this tick, as recorded
        # The last behaviour's tree as it ended (kind, snapshot rows), kept until the next one starts,
        # so a status page still shows which node finished or failed. Observed, never steers.
        self.last_tree: tuple[str, list[dict[str, Any]]] | None = None

    # ------------------------------------------------------------------------------------ the tick
    @property
    def shut_down(self) -> bool:
        return self.lifecycle.top == "Shutdown"

    @property
    def state(self) -> str:
        return self.lifecycle.state

    def step(self, t: float, frame: SensorFrame, inbox: Sequence[Inbound]) -> TickResult:
        self._t = t
        self._events, self._outbox = [], []
        self._ended = None
        queries: list[_Request] = []
        for item in inbox:
            request = self._receive(item)
            if request is None:
                continue
            if request.header.command_code >= 0x2000:
                queries.append(request)  # answered after the tick, so replies describe it
            else:
                self._command(request)

        self.percepts = percepts = self.perception.update(frame, drive_sign(self._command_out))
        self._safety(frame, percepts)
        command = self._command_out = self._decide(percepts)

        for request in queries:
            self._query(request)
        self._periodic_reports(t)
        return TickResult(command, self._outbox, self._record(percepts))

    def _decide(self, percepts: Any) -> ActuatorCommand:
        lc = self.lifecycle
        if lc.running is not None and self.running is not None:
            command = self.running.runner.tick(percepts)
            self._watch_progress()
            status = self.running.runner.status.name
            if status in ("SUCCESS", "FAILURE"):
                self.last_result = {
                    "behaviour": self.running.kind,
                    "result": status,
                    "steps": self._steps_counted(),
                    "t": self._t,
                }
                self._event(
                    "complete", behaviour=self.running.kind, result=status, steps=self._steps_counted()
                )
                lc.fire("complete")  # leaving Executing halts the tree: STOP this tick
                return STOP
            return command.clamped()
        if lc.idle:
            if self._t > self._teleop_until and not self.teleop.is_stop:
                self._event("teleop_timeout", after_s=self.profile.teleop_timeout_s)
                self.teleop = STOP
            return self.teleop
        return STOP

    def _safety(self, frame: SensorFrame, percepts: Any) -> None:
        # percepts.stale: timeouts plus the frame's device faults, less one-off decode errors
        # (ipd.core.perception.TRANSIENT_FAULTS) that lose a sample, not the device.
        problems = sorted(set(getattr(percepts, "stale", ()) or ()))
        lc = self.lifecycle
        if problems:
            self.counters["sensor_faults"] += 1
            if lc.may("fail"):
                self._event("failure", reason="sensor", devices=problems)
                lc.fire("fail")
                self.teleop = STOP
        elif lc.top == "Initialize":
            lc.fire("initialized")

    # --------------------------------------------------------------------------- receive and route
    def _receive(self, item: Inbound) -> _Request | None:
        self.counters["datagrams"] += 1
        try:
            header, message = jc.decode(item.data)
        except DecodeError as exc:
            self.counters["malformed"] += 1
            self.counters[f"malformed:{type(exc).__name__}"] += 1
            self._event("dropped", why="malformed", error=type(exc).__name__, detail=str(exc), peer=item.peer)
            return None
        component = self.node.route(header.destination)
        if component is None:
            self.counters["unroutable"] += 1
            self._event("dropped", why="unroutable", destination=str(header.destination), peer=item.peer)
            return None
        if isinstance(message, jc.Unknown):
            self.counters["unknown"] += 1
            self._event("dropped", why="unknown", command_code=header.command_code, peer=item.peer)
            return None
        self.counters["messages"] += 1
        return _Request(header, message, component, item)

    # ------------------------------------------------------------------------------------ commands
    def _command(self, request: _Request) -> None:
        name = type(request.message).__name__
        source = request.header.source
        handler = getattr(self, f"_on_{name}", None)
        if handler is None:
            self._refuse(request, "not a command this component accepts")
            return
        control = self.control[request.component]
        if not control.allows(source, request.header.command_code):
            holder = control.controller
            self._refuse(
                request, "not in control" + (f" (held by {holder})" if holder else " (take control first)")
            )
            return
        try:
            reason = handler(request)
        except Exception as exc:  # a bug must not take the tick down: refuse, count, log
            self.counters["errors"] += 1
            reason = f"internal error: {type(exc).__name__}: {exc}"
        if reason:
            self._refuse(request, reason)
        else:
            self._accept(request)

    def _accept(self, request: _Request, **detail: Any) -> None:
        self.counters["accepted"] += 1
        self._event(
            "accepted", message=type(request.message).__name__, source=str(request.header.source), **detail
        )
        self._ack(request, ACK)

    def _refuse(self, request: _Request, reason: str) -> None:
        self.counters["refused"] += 1
        self._event(
            "refused",
            message=type(request.message).__name__,
            source=str(request.header.source),
            component=request.component,
            reason=reason,
        )
        self._ack(request, NAK)

    def _ack(self, request: _Request, code: int) -> None:
        if request.header.ack_nak == ACK_NAK_REQUIRED:
            self._send(request, request.message, ack_nak=code)

    def _lifecycle(self, trigger: str) -> str | None:
        if self.lifecycle.fire(trigger):
            if trigger != "resume":
                self.teleop = STOP
            return None
        return f"not allowed in state {self.lifecycle.state}"

    def _on_Standby(self, request: _Request) -> str | None:
        return self._lifecycle("standby")

    def _on_Resume(self, request: _Request) -> str | None:
        return self._lifecycle("resume")

    def _on_Reset(self, request: _Request) -> str | None:
        return self._lifecycle("reset")

    def _on_Shutdown(self, request: _Request) -> str | None:
        return self._lifecycle("shutdown")

    def _on_SetEmergency(self, request: _Request) -> str | None:
        if self.lifecycle.top == "Emergency":
            return None  # already stopped: accepted, nothing to do
        return self._lifecycle("set_emergency")

    def _on_ClearEmergency(self, request: _Request) -> str | None:
        return self._lifecycle("clear_emergency")

    def _on_SetComponentAuthority(self, request: _Request) -> str | None:
        self.control[request.component].set_authority(request.message.authority_code)
        return None

    def _on_RequestComponentControl(self, request: _Request) -> str | None:
        control = self.control[request.component]
        decision: ControlDecision[Address] = control.request(
            request.header.source, request.message.authority_code
        )
        if decision.preempted is not None:
            self._notify_preempted(request.component, decision.preempted)
        if decision.granted:
            self._controller_peers[request.component] = (request.inbound.peer, request.inbound.framing)
        if decision.reply == "confirm":
            self._send(request, jc.ConfirmComponentControl(response_code=decision.response_code))
        else:
            self._send(request, jc.RejectComponentControl())
        self._event(
            "control",
            component=request.component,
            source=str(request.header.source),
            authority=request.message.authority_code,
            granted=decision.granted,
            reason=decision.reason,
        )
        return None if decision.granted else decision.reason

    def _on_ReleaseComponentControl(self, request: _Request) -> str | None:
        if self.control[request.component].release(request.header.source):
            self._controller_peers.pop(request.component, None)
            self._event(
                "control", component=request.component, source=str(request.header.source), released=True
            )
            return None
        return "not the controller"

    def _on_CreateServiceConnection(self, request: _Request) -> str | None:
        m = request.message
        confirmation, _ = self.connections.create(
            self._t,
            request.component,
            m.command_code,
            m.periodic_update_rate_hz,
            m.presence_vector,
            request.header.source,
            request.inbound.peer,
            request.inbound.framing,
        )
        self._send(
            request,
            jc.ConfirmServiceConnection(
                command_code=confirmation.command_code,
                instance_id=confirmation.instance_id,
                confirmed_periodic_update_rate_hz=confirmation.confirmed_periodic_update_rate_hz,
                response_code=confirmation.response_code,
            ),
        )
        if confirmation.response_code:
            return f"service connection refused (code {confirmation.response_code})"
        return None

    def _on_ActivateServiceConnection(self, request: _Request) -> str | None:
        m = request.message
        ok = self.connections.activate(self._t, m.command_code, m.instance_id, request.header.source)
        return None if ok else "no such service connection"

    def _on_SuspendServiceConnection(self, request: _Request) -> str | None:
        m = request.message
        ok = self.connections.suspend(m.command_code, m.instance_id, request.header.source)
        return None if ok else "no such service connection"

    def _on_TerminateServiceConnection(self, request: _Request) -> str | None:
        m = request.message
        ok = self.connections.terminate(m.command_code, m.instance_id, request.header.source)
        return None if ok else "no such service connection"

    def _on_SetWrenchEffort(self, request: _Request) -> str | None:
        if request.component != PRIMITIVE_DRIVER:
            return "Set Wrench Effort goes to the Primitive Driver (33)"
        if self.lifecycle.running is not None:
            return f"the IPD owns the wrench while {self.lifecycle.running} runs"
        if not self.lifecycle.idle:
            return f"not allowed in state {self.lifecycle.state}"
        m = request.message
        self._teleop_until = self._t + self.profile.teleop_timeout_s
        self.teleop = ActuatorCommand(
            linear_x_pct=m.propulsive_linear_x
            if m.propulsive_linear_x is not None
            else self.teleop.linear_x_pct,
            rotational_z_pct=m.propulsive_rotational_z
            if m.propulsive_rotational_z is not None
            else self.teleop.rotational_z_pct,
        ).clamped()
        return None

    def _on_SetAuxiliaryActuators(self, request: _Request) -> str | None:
        if request.component != IPD:
            return "Set Auxiliary Actuators goes to the IPD (99)"
        m = request.message
        pv = m.presence_vector or 0
        absent = [k for k in (1, 2, 3, 4, 7, 8) if pv & _AUX_BITS[k]]
        if absent:
            return f"aux actuator {absent[0]} is not present on this platform (5 = front, 6 = rear)"
        targets: dict[int, float] = {}
        for k in (FRONT_AUX, REAR_AUX):
            value = getattr(m, f"aux_actuator_{k}")
            if pv & _AUX_BITS[k] and value is not None:
                deg = math.degrees(value)
                if not self.profile.flipper_min_deg <= deg <= self.profile.flipper_max_deg:
                    return (
                        f"aux actuator {k}: {deg:.1f} deg is outside "
                        f"{self.profile.flipper_min_deg:g}..{self.profile.flipper_max_deg:g}"
                    )
                targets[k] = value
        if not targets:
            return "no aux actuator 5 or 6 given"
        if self.lifecycle.top != "Ready":
            return f"not allowed in state {self.lifecycle.state}"
        from ipd.trees.builders import aux_actuator_tree

        front = math.degrees(targets[FRONT_AUX]) if FRONT_AUX in targets else None
        rear = math.degrees(targets[REAR_AUX]) if REAR_AUX in targets else None
        root = aux_actuator_tree(front, rear, self.profile, self.halt_controller)
        self._start("AuxActuators", root, None, {"front_deg": front, "rear_deg": rear})
        self.aux_commanded.update(targets)
        return None

    def _on_SetBehavior(self, request: _Request) -> str | None:
        if request.component != IPD:
            return "Set Behavior goes to the IPD (99)"
        m = request.message
        if m.behavior not in SUPPORTED_BEHAVIORS:
            return f"behaviour {m.behavior} is not defined on this platform (1 = ascend, 2 = descend)"
        pv = m.presence_vector or 0
        missing = [k for k in (1, 2, 3, 5) if not pv & (1 << (k - 1)) or getattr(m, f"parameter_{k}") is None]
        if missing:
            return f"parameter {missing[0]} is required (1 rise in, 2 run in, 3 steps, 5 heading deg)"
        rise, run, steps, heading = m.parameter_1, m.parameter_2, m.parameter_3, m.parameter_5
        if not (1 <= rise <= 24 and 1 <= run <= 48 and 1 <= steps <= 200):
            return f"stairs out of range: rise {rise} in, run {run} in, {steps} steps"
        if not math.isfinite(heading):
            return "stair heading must be a finite number of degrees"
        if self.lifecycle.top != "Ready":
            return f"not allowed in state {self.lifecycle.state}"
        params = StairParams(float(rise), float(run), int(steps), float(heading) % 360.0)
        kind = f"Behavior{m.behavior}"
        echo = {"parameter_1": rise, "parameter_2": run, "parameter_3": steps, "parameter_5": heading}
        if self.running is not None and self.running.kind == kind and self.running.params == echo:
            # Idempotent: a duplicated or retried datagram must not restart the climb and zero its count.
            self._event("duplicate", behaviour=kind, params=echo)
            return None
        root = _tree_builders()[kind](params, self.profile, self.halt_controller)
        self._start(kind, root, SUPPORTED_BEHAVIORS[m.behavior], echo)
        return None

    def _start(self, kind: str, root: Any, mode: str | None, params: dict[str, Any]) -> None:
        """Replace whatever runs (the lifecycle halts it on exit) and start ``root``."""
        from ipd.trees.runner import BehaviorRunner, TreeRecorder

        trigger = {
            "AuxActuators": "execute_aux",
            "Behavior1": "execute_behavior1",
            "Behavior2": "execute_behavior2",
        }
        self.teleop = STOP
        self.lifecycle.fire(trigger[kind])  # exits a running leaf first: its tree is halted
        if mode is not None:
            # A fresh signal chain for each behaviour, exactly as ``ipd sim`` starts one: filter and
            # counter state from a long idle spell must not leak into the count.
            self.perception = Perception(self.profile)
            self.perception.reset(mode)
        runner = BehaviorRunner(root, self.profile, self.namespace)
        self.last_tree = None
        self.running = _RunningBehaviour(kind, runner, params, TreeRecorder(runner))
        self._last_steps, self._last_stage = None, None
        self._event("start", behaviour=kind, params=params)

    def _halt_running(self, leaving: str) -> None:
        """Lifecycle hook: every exit from Executing halts the running tree cleanly."""
        if self.running is None:
            return
        recorder = self.running.recorder
        if recorder is not None:  # the trace shows the tree as it ended (which node failed, ...)
            self._ended = (recorder, *recorder.observe())
        self.last_tree = (self.running.kind, self.running.runner.snapshot())
        self.running.runner.halt()
        self._event("halted", behaviour=self.running.kind, leaving=leaving)
        self.running = None

    def _watch_progress(self) -> None:
        runner = self.running.runner if self.running else None
        if runner is None:
            return
        stage = (getattr(runner, "stage", None), getattr(runner, "stage_name", None))
        if stage != self._last_stage:
            self._last_stage = stage
            self._event("stage", behaviour=self.running.kind, stage=stage[0], name=stage[1])
        if self.running.kind != "AuxActuators":
            steps = self._steps_counted()
            if self._last_steps is not None and steps != self._last_steps:
                self._event("step", count=steps, delta=steps - self._last_steps)
            self._last_steps = steps

    def _steps_counted(self) -> int:
        return int(getattr(self.percepts, "step_count", 0) or 0)

    # ------------------------------------------------------------------------------------- queries
    def _query(self, request: _Request) -> None:
        name = type(request.message).__name__
        if name == "ReportHeartbeatPulse":  # a peer's liveness pulse: noted, never answered
            self.counters["heartbeats"] += 1
            return
        reply = getattr(self, f"_reply_{name}", None)
        try:
            message = reply(request) if reply is not None else None
        except Exception as exc:  # as for commands: counted and logged, never raised into the tick
            self.counters["errors"] += 1
            self._event("dropped", why="error", message=name, error=f"{type(exc).__name__}: {exc}")
            return
        if message is None:
            self.counters["unsupported"] += 1
            self._event("dropped", why="unsupported", message=name, component=request.component)
            return
        self.counters["queries"] += 1
        self._send(request, message)

    def _reply_QueryComponentStatus(self, request: _Request) -> jc.Message:
        return self._report(0x4002, request.component, 0)

    def _reply_QueryComponentAuthority(self, request: _Request) -> jc.Message:
        return jc.ReportComponentAuthority(authority_code=self.control[request.component].authority)

    def _reply_QueryComponentControl(self, request: _Request) -> jc.Message:
        control = self.control[request.component]
        a = control.controller or Address()
        return jc.ReportComponentControl(
            subsystem_id=a.subsystem,
            node_id=a.node,
            component_id=a.component,
            instance_id=a.instance,
            authority_code=control.controller_authority if control.controller else 0,
        )

    def _reply_QueryHeartbeatPulse(self, request: _Request) -> jc.Message:
        return jc.ReportHeartbeatPulse()

    def _reply_QueryGlobalPose(self, request: _Request) -> jc.Message | None:
        if request.component not in (GLOBAL_POSE_SENSOR, IPD):
            return None
        return self._report(0x4402, request.component, request.message.presence_vector)

    def _reply_QueryWrenchEffort(self, request: _Request) -> jc.Message | None:
        if request.component != PRIMITIVE_DRIVER:
            return None
        return self._report(0x4405, request.component, request.message.presence_vector)

    def _reply_QueryAuxiliaryActuators(self, request: _Request) -> jc.Message | None:
        if request.component != IPD:
            return None
        return self._report(0x5FF1, request.component, request.message.presence_vector)

    def _reply_QueryBehavior(self, request: _Request) -> jc.Message | None:
        if request.component != IPD:
            return None
        return self._report(
            0x5FF1 + request.message.behavior, request.component, request.message.presence_vector
        )

    def _report(self, code: int, component: int, presence_vector: int | None) -> jc.Message:
        """The inform message ``code`` as of now, limited to the fields ``presence_vector`` asks for."""
        wanted = 0xFFFFFFFF if presence_vector is None else presence_vector
        if code == 0x4002:
            return jc.ReportComponentStatus(
                primary_status_code=self.lifecycle.status_code,
                secondary_status_code=_RUNNING_CODE[self.lifecycle.running],
            )
        if code == 0x4402:
            return self._pose(wanted)
        if code == 0x4405:
            pv = wanted & 0b100001  # propulsive linear X (bit 0), rotational Z (bit 5)
            wrench = self._command_out
            return jc.ReportWrenchEffort(
                presence_vector=pv,
                propulsive_linear_x=wrench.linear_x_pct if pv & 1 else None,
                propulsive_rotational_z=wrench.rotational_z_pct if pv & 0b100000 else None,
            )
        if code == 0x5FF1:
            fields_ = {f"aux_actuator_{k}": v for k, v in self.aux_commanded.items() if wanted & _AUX_BITS[k]}
            pv = sum(_AUX_BITS[k] for k in self.aux_commanded if wanted & _AUX_BITS[k])
            return jc.ReportAuxiliaryActuators(presence_vector=pv, **fields_)
        behavior = code - 0x5FF1
        running = self.running
        if running is None or running.kind != f"Behavior{behavior}":
            return jc.ReportBehavior(behavior=behavior, presence_vector=0)
        p = running.params
        values = {
            "parameter_1": p["parameter_1"],
            "parameter_2": p["parameter_2"],
            "parameter_3": p["parameter_3"],
            "parameter_4": max(0, self._steps_counted()),
            "parameter_5": p["parameter_5"],
            "parameter_6": float(getattr(running.runner, "stage", 0) or 0),
        }
        pv = _BEHAVIOR_REPORT_PV & wanted
        present = {k: v for k, v in values.items() if pv & (1 << (int(k.rsplit("_", 1)[1]) - 1))}
        return jc.ReportBehavior(behavior=behavior, presence_vector=pv, **present)

    def _pose(self, wanted: int) -> jc.Message:
        p = self.percepts
        values: dict[str, float] = {}
        heading = getattr(p, "heading_deg", None)
        pitch = getattr(p, "pitch_deg", None)
        if heading is not None and math.isfinite(heading) and wanted & _POSE_PV_YAW:
            values["yaw_rad"] = math.radians((heading + 180.0) % 360.0 - 180.0)  # compass -> -pi..pi
        if pitch is not None and math.isfinite(pitch) and wanted & _POSE_PV_PITCH:
            values["pitch_rad"] = math.radians(pitch)
        if values and wanted & _POSE_PV_ATT_RMS:
            values["attitude_rms_rad"] = _ATTITUDE_RMS_RAD
        bits = {"roll_rad": _POSE_PV_ROLL, "pitch_rad": _POSE_PV_PITCH, "yaw_rad": _POSE_PV_YAW}
        bits["attitude_rms_rad"] = _POSE_PV_ATT_RMS
        return jc.ReportGlobalPose(presence_vector=sum(bits[k] for k in values), **values)

    # ----------------------------------------------------------------------------------- reporting
    def _periodic_reports(self, t: float) -> None:
        for sc in self.connections.due(t):
            message = self._report(sc.command_code, sc.component, sc.presence_vector)
            self.counters["reports"] += 1
            self._emit(
                sc.peer,
                sc.framing,
                message,
                destination=sc.subscriber,
                source=self.node.address(sc.component),
                service_connection=True,
            )

    def _send(self, request: _Request, message: jc.Message, ack_nak: int = 0) -> None:
        self._emit(
            request.inbound.peer,
            request.inbound.framing,
            message,
            destination=request.header.source,
            source=self.node.address(request.component),
            ack_nak=ack_nak,
        )

    def _notify_preempted(self, component: int, controller: Address) -> None:
        """Reject Component Control to a controller that lost control to a higher authority
        (RA 3.3), sent to the peer it took control from."""
        self._event("preempted", component=component, controller=str(controller))
        peer = self._controller_peers.pop(component, None)
        if peer is not None:
            self._emit(
                peer[0],
                peer[1],
                jc.RejectComponentControl(),
                destination=controller,
                source=self.node.address(component),
            )

    def _state_changed(self, previous: str, state: str, trigger: str) -> None:
        self._event("state", previous=previous, state=state, trigger=trigger)

    def _emit(self, peer: str, framing: str, message: jc.Message, **header: Any) -> None:
        self._sequence = (self._sequence + 1) & 0xFFFF
        data = jc.encode(message, sequence_number=self._sequence, **header)
        self._outbox.append(Outbound(peer, framing, data))
        self.counters["sent"] += 1

    def _event(self, kind: str, **detail: Any) -> None:
        self._events.append({"event": kind, **detail})

    def _record(self, percepts: Any) -> dict[str, Any]:
        """The tick's record (docs/trace_format.md, version 2), built field by field from known types:
        it runs every tick, so no reflection and no per-node dicts but the changed ones."""
        running = self.running
        lc = self.lifecycle
        record: dict[str, Any]
        if running is not None:
            runner = running.runner
            recorder = running.recorder
            statuses, changes = recorder.observe()
            record = {
                "state": lc.state,
                "status_code": lc.status_code,
                "behaviour": running.kind,
                "params": running.params,
                "protocol": runner.protocol,
                "stage": runner.stage,
                "stage_name": runner.stage_name,
                "tree_status": runner.status.name,
                "tree": statuses,
                "tree_changes": changes,
            }
        else:
            record = {
                "state": lc.state,
                "status_code": lc.status_code,
                "behaviour": None,
                "params": None,
                "protocol": None,
                "stage": None,
                "stage_name": None,
                "tree_status": None,
            }
            if self._ended is not None:  # halted or complete this tick: the tree as it ended
                recorder, statuses, changes = self._ended
                record["tree"], record["tree_changes"] = statuses, changes
            else:
                recorder = None
                record["tree"], record["tree_changes"] = None, []
        if recorder is not None and not recorder.announced:
            recorder.announced = True
            record["tree_nodes"] = recorder.structure  # a new tree: its own trace line (ipd.service.trace)
        record["percepts"] = _percepts_json(percepts)
        record["teleop"] = command_to_json(self.teleop)
        record["controllers"] = {
            key: str(ctl.controller) if ctl.controller else None for key, ctl in self._control_keys
        }
        record["last_result"] = self.last_result
        record["counters"] = dict(sorted(self.counters.items()))
        record["events"] = self._events
        return record
