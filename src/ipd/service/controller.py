"""The controller: everything that decides, as one pure, deterministic step per tick.

``Controller.step(t, frame, inbox)`` takes the tick's time, its raw sensor frame and the raw JAUS
datagrams received since the last tick, and returns the actuator command, the datagrams to send and
the trace record. It does no I/O and reads no clock, so replay (``ipd replay``) re-executes a
recorded run with this same code and gets the same outputs, tick for tick.

It is made of three parts, each in its own module:

* the JAUS endpoint (``ipd.service.endpoint``): decode, route by destination to the IPD (99), the
  Primitive Driver (33) or the Global Pose Sensor (38), gate commands on component control
  (``ipd.service.authority``), ACK/NAK, replies and service-connection reports, all looked up in
  tables keyed by message class (the registrations are :meth:`Controller._register`);
* the behaviour supervisor (``ipd.service.supervisor``): the lifecycle, the running behaviour
  (``ipd.service.behaviours``), tele-operation, and how the last behaviour ended;
* perception (``ipd.core.perception``) and the safety rule, here.

One step (ARCHITECTURE.md, "One tick"; thesis fig. 3-2): commands are applied in arrival order,
between ticks, never mid-tick; then perception over the frame; then safety (a sensor past its
profile timeout or a device fault stops the robot this tick and sends the IPD to Failure;
Initialize moves to Ready once every sensor is healthy); then the supervisor decides the command
(the running tree's; idle in Ready, the operator's wrench; else STOP); then queries are answered and
periodic reports sent, so they describe this tick.

Readings taken (documented in the README's Service section): Set Emergency is accepted from any
source, needs no control, and applies at the start of the next tick (so that tick outputs STOP).
The node has one lifecycle: core lifecycle messages to any hosted component act on it, and all
three report its status. Discovery (``ipd.service.discovery``, when configured, as ``ipd run``
always is): Report Heartbeat Pulse once a second of ``t``, the identification, configuration,
services and event messages answered for the node and its node manager address (component 1), and
the configuration event sent when the node shuts down.
"""

from __future__ import annotations

import functools
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import jaus_codec as jc
from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.core.perception import Perception, Percepts, drive_sign
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_estimator import prepare as prepare_flight
from ipd.core.stair_geometry import StairParams
from ipd.service.access import AllowList
from ipd.service.behaviours import BEHAVIOURS, WRENCH_PV, running_code, secondary_status
from ipd.service.discovery import Discovery, DiscoveryConfig, Received
from ipd.service.endpoint import ACK, ACK_NAK_REQUIRED, NAK, Endpoint, Inbound, Outbound, Screened
from ipd.service.lifecycle import Lifecycle
from ipd.service.node import GLOBAL_POSE_SENSOR, IPD, PRIMITIVE_DRIVER, Node
from ipd.service.supervisor import RunningBehaviour, Supervisor, stair_target
from ipd.service.tick_record import controller_fields
from jaus_codec import Address

__all__ = [
    "ACK",
    "ACK_NAK_REQUIRED",
    "NAK",
    "REPORTS",
    "Controller",
    "Inbound",
    "Outbound",
    "Screened",
    "TickResult",
]

_POSE_PV_ROLL, _POSE_PV_PITCH, _POSE_PV_YAW, _POSE_PV_ATT_RMS = 1 << 4, 1 << 5, 1 << 6, 1 << 7
_ATTITUDE_RMS_RAD = math.radians(1.0)  # TCM2-20 on an incline (thesis 2.3.3)

# Reports a service connection may carry, by the component that provides them.
REPORTS: tuple[tuple[int, int], ...] = (
    (IPD, jc.ReportComponentStatus.COMMAND_CODE),
    *((IPD, b.report_code) for b in BEHAVIOURS),  # aux actuators, behaviour 1, behaviour 2
    (IPD, jc.ReportGlobalPose.COMMAND_CODE),
    (GLOBAL_POSE_SENSOR, jc.ReportGlobalPose.COMMAND_CODE),
    (PRIMITIVE_DRIVER, jc.ReportWrenchEffort.COMMAND_CODE),
)

# RA 3.3 core lifecycle commands -> the lifecycle trigger each fires.
LIFECYCLE_COMMANDS: dict[type[jc.Message], str] = {
    jc.Standby: "standby",
    jc.Resume: "resume",
    jc.Reset: "reset",
    jc.Shutdown: "shutdown",
    jc.SetEmergency: "set_emergency",
    jc.ClearEmergency: "clear_emergency",
}


@dataclass
class TickResult:
    command: ActuatorCommand
    outbox: list[Outbound]
    record: dict[str, Any]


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
        discovery: DiscoveryConfig | None = None,
        allow: AllowList | None = None,
        status_outcome: bool = True,
    ) -> None:
        """``status_outcome``: Report Component Status carries the last behaviour's outcome
        (``ipd.service.behaviours.secondary_status``); False replays traces recorded before it
        (their header lacks ``status_outcome``)."""
        address = address or Address(1, 1, IPD, 1)
        self.status_outcome = status_outcome
        self.profile = profile
        self.node = Node(address.subsystem, address.node, address.instance)
        self.halt_controller = halt_controller
        self.namespace = namespace
        self.counters: Counter[str] = Counter()
        self._events: list[dict[str, Any]] = []
        self.perception = Perception(profile)
        self.percepts: Any = None
        self.endpoint = Endpoint(
            self.node, authority, profile.tick_hz, REPORTS, self.counters, self._event, allow=allow
        )
        # Being found by an OpenJAUS system; None (simulation, campaign, traces recorded before it)
        # sends nothing unasked.
        self.discovery = Discovery(self.node, discovery) if discovery is not None else None
        self.allow = allow
        self._offline_told = False
        self.supervisor = Supervisor(
            profile, halt_controller, namespace, self._event, self._fresh_perception, self._steps_counted
        )
        self._control_keys = [(str(c), ctl) for c, ctl in self.endpoint.control.items()]  # for the record
        self._command_out = STOP
        self._t = 0.0
        self._register()

    def _register(self) -> None:
        """What this node does with each message it understands beyond the RA 3.3 core (which the
        endpoint registers itself): one line a message."""
        e, s = self.endpoint, self.supervisor
        for message, trigger in LIFECYCLE_COMMANDS.items():
            e.on_command(message, lambda request, trigger=trigger: s.lifecycle_command(trigger))
        e.on_command(jc.SetWrenchEffort, s.set_wrench)
        e.on_command(jc.SetAuxiliaryActuators, s.set_aux)
        e.on_command(jc.SetBehavior, s.set_behavior)
        e.on_report(jc.ReportComponentStatus, self._report_status)
        e.on_report(jc.ReportGlobalPose, self._report_pose)
        e.on_report(jc.ReportWrenchEffort, self._report_wrench)
        e.on_report(jc.ReportAuxiliaryActuators, s.report_aux)
        e.on_report(jc.ReportBehavior, s.report_behavior)
        e.answer(jc.QueryComponentStatus, jc.ReportComponentStatus)
        e.answer(jc.QueryGlobalPose, jc.ReportGlobalPose, (GLOBAL_POSE_SENSOR, IPD))
        e.answer(jc.QueryWrenchEffort, jc.ReportWrenchEffort, (PRIMITIVE_DRIVER,))
        e.answer(jc.QueryAuxiliaryActuators, jc.ReportAuxiliaryActuators, (IPD,))
        e.answer(jc.QueryBehavior, jc.ReportBehavior, (IPD,), fixed=lambda m: {"behavior": m.behavior})
        if self.discovery is not None:
            for message in self.discovery.handlers():
                e.on_node_message(message, self._discover)

    def _discover(self, header: jc.Header, message: jc.Message, item: Inbound) -> list[Any] | None:
        assert self.discovery is not None
        if isinstance(message, jc.ReportHeartbeatPulse):
            self.counters["heartbeats"] += 1
        sends = self.discovery.handle(Received(header, message, item.peer, item.framing))
        if sends is not None:
            self.counters["discovery"] += 1
        return sends

    # ------------------------------------------------------------------------------------ the tick
    def step(self, t: float, frame: SensorFrame, inbox: Sequence[Inbound]) -> TickResult:
        self._t = t
        self._events = []
        self.endpoint.begin(t)
        self.supervisor.begin(t)
        queries = self.endpoint.receive(inbox)  # commands are applied now, in arrival order

        cmd_out = self._command_out  # the drive hint, and the estimator's odometry
        self.percepts = percepts = self.perception.update(frame, drive_sign(cmd_out), cmd_out.linear_x_pct)
        self._safety(percepts)
        command = self._command_out = self.supervisor.decide(percepts)

        self.endpoint.answer_queries(queries)  # answered after the tick, so replies describe it
        self.endpoint.periodic_reports(t)
        if self.discovery is not None:
            sends = self.discovery.on_tick(t)
            if self.shut_down and not self._offline_told:  # the node leaves: tell the subscribers
                self._offline_told = True
                sends += self.discovery.configuration_changed(offline=True)
            for send in sends:
                self.endpoint.emit(
                    send.peer, send.framing, send.message, destination=send.destination, source=send.source
                )
        return TickResult(command, self.endpoint.outbox, self._record(percepts))

    def _safety(self, percepts: Any) -> None:
        # percepts.stale: timeouts plus the frame's device faults, less one-off decode errors
        # (ipd.core.perception.TRANSIENT_FAULTS) that lose a sample, not the device.
        problems = sorted(set(getattr(percepts, "stale", ()) or ()))
        if problems:
            self.counters["sensor_faults"] += 1
            self.supervisor.fail(problems)
        elif self.lifecycle.top == "Initialize":
            self.lifecycle.fire("initialized")

    def _fresh_perception(self, mode: str, target: Any = None) -> None:
        """A fresh signal chain for each behaviour, exactly as ``ipd sim`` starts one: filter and
        counter state from a long idle spell must not leak into the count. ``target``: the flight,
        when the behaviour climbs one (the stair-position estimator needs it)."""
        self.perception = Perception(self.profile)
        stairs = target if isinstance(target, StairParams) else None
        self.perception.reset(mode, stairs)  # type: ignore[arg-type]

    def _steps_counted(self) -> int:
        return int(getattr(self.percepts, "step_count", 0) or 0)

    def _event(self, kind: str, **detail: Any) -> None:
        self._events.append({"event": kind, **detail})

    # ------------------------------------------------------------------- what the parts hold (API)
    @property
    def lifecycle(self) -> Lifecycle:
        return self.supervisor.lifecycle

    @property
    def state(self) -> str:
        return self.supervisor.lifecycle.state

    def routes(self, destination: Address) -> bool:
        """Whether a datagram for ``destination`` can reach anything here: a hosted component, or
        (with discovery) the node-manager address this node answers for. The service drops the
        rest before the tick as unroutable."""
        if self.node.route(destination) is not None:
            return True
        return self.discovery is not None and self.discovery.answers_for(destination) is not None

    def screen(self, data: bytes, peer: str, framing: str, t: float) -> Screened | None:
        """What the service drops before the tick, and why: a message that does not decode
        (``malformed``), is for nothing here (``unroutable``, :meth:`routes`), or is a command the
        tick would refuse as unauthorised (``not_allowed``, ``not_in_control``:
        ``Endpoint.screen``, which also gives the NAK to send). None: the tick takes it. Each of
        these could change nothing but a counter, so the trace keeps counts and a sample of them
        (docs/trace_format.md) and replay, which never sees them, stays exact."""
        try:
            header, message = jc.decode(data)
        except jc.DecodeError:
            return Screened("malformed")
        if not self.routes(header.destination):
            return Screened("unroutable")
        return self.endpoint.screen(header, message, data, peer, framing, t)

    def preparation(self, data: bytes) -> Callable[[], object] | None:
        """What a behaviour this datagram would start needs built before its tick, as a call the
        service runs off the tick (``DatagramQueue``), or None. A Set Behavior of a stair behaviour
        with the stair-position estimator needs the flight's model (tens of ms of CPU, more than a
        tick can spare: ``ipd.core.stair_estimator.prepare``); the tick then finds it cached. Pure
        and idempotent: replay, which never calls it, builds the same model in the tick."""
        if self.profile.counter != "estimator":
            return None
        try:
            _, message = jc.decode(data)
        except jc.DecodeError:
            return None
        if not isinstance(message, jc.SetBehavior):
            return None
        target = stair_target(message)
        if isinstance(target, str) or target[0].perception_mode is None:
            return None
        behaviour, params = target
        return functools.partial(prepare_flight, self.profile, params, behaviour.perception_mode)

    @property
    def shut_down(self) -> bool:
        return self.supervisor.lifecycle.top == "Shutdown"

    @property
    def running(self) -> RunningBehaviour | None:
        return self.supervisor.running

    @property
    def teleop(self) -> ActuatorCommand:
        return self.supervisor.teleop

    @property
    def aux_commanded(self) -> dict[int, float]:
        return self.supervisor.aux_commanded

    @property
    def last_result(self) -> dict[str, Any] | None:
        """The last behaviour that completed on its own (traced): behaviour, result, steps, t."""
        return self.supervisor.last_result

    @property
    def last_outcome(self) -> dict[str, Any] | None:
        """The last behaviour that ended, however: behaviour, name, result (SUCCESS, FAILURE,
        EMERGENCY, STOPPED), reason, steps, t. Not traced: replay derives it again."""
        return self.supervisor.last_outcome

    @property
    def last_refusal(self) -> dict[str, Any] | None:
        """The last refused command: message, source, component, reason, t."""
        return self.endpoint.last_refusal

    @property
    def last_tree(self) -> tuple[str, list[dict[str, Any]]] | None:
        return self.supervisor.last_tree

    @property
    def control(self) -> dict[int, Any]:
        return self.endpoint.control

    @property
    def connections(self) -> Any:
        return self.endpoint.connections

    @property
    def _ended(self) -> tuple[Any, str, list[Any]] | None:
        return self.supervisor.ended

    # ------------------------------------------------------------------------------------- reports
    def _report_status(self, component: int, presence_vector: int | None) -> jc.Message:
        running = self.lifecycle.running
        secondary = (
            secondary_status(running, self.last_outcome) if self.status_outcome else running_code(running)
        )
        return jc.ReportComponentStatus(
            primary_status_code=self.lifecycle.status_code, secondary_status_code=secondary
        )

    def _report_wrench(self, component: int, presence_vector: int | None) -> jc.Message:
        wanted = 0xFFFFFFFF if presence_vector is None else presence_vector
        pv = wanted & WRENCH_PV
        wrench = self._command_out
        return jc.ReportWrenchEffort(
            presence_vector=pv,
            propulsive_linear_x=wrench.linear_x_pct if pv & 1 else None,
            propulsive_rotational_z=wrench.rotational_z_pct if pv & 0b100000 else None,
        )

    def _report_pose(self, component: int, presence_vector: int | None) -> jc.Message:
        wanted = 0xFFFFFFFF if presence_vector is None else presence_vector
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

    # --------------------------------------------------------------------------------- the record
    def _record(self, percepts: Percepts) -> dict[str, Any]:
        """The tick's record (``ipd.service.tick_record``, docs/trace_format.md)."""
        running = self.running
        lc = self.lifecycle
        return controller_fields(
            state=lc.state,
            status_code=lc.status_code,
            behaviour=running.kind if running else None,
            params=running.params if running else None,
            runner=running.runner if running else None,
            recorder=running.recorder if running else None,
            ended=self._ended,
            percepts=percepts,
            teleop=self.teleop,
            controllers=((key, ctl.controller) for key, ctl in self._control_keys),
            last_result=self.last_result,
            counters=self.counters,
            events=self._events,
        )
