"""The node's JAUS endpoint: decode, route, gate on control, dispatch, ACK/NAK, replies and reports.

Pure like the controller that owns it: it is handed the tick's datagrams and time, appends what it
sends to an outbox, and reads no clock. What it does with a message is looked up in tables keyed by
message class, filled by registration (one line each):

* ``on_command(jc.Standby, handler)``: a command (code < 0x2000); ``handler(request)`` returns None
  to accept it or the reason it is refused. Commands are applied in arrival order, before the tick.
* ``on_query(jc.QueryComponentControl, handler)``: a query or inform message; ``handler(request)``
  returns the reply, None (not supported here: counted and dropped) or :data:`NOTED` (taken in, no
  reply). Queries are answered after the tick, so replies describe it.
* ``on_report(jc.ReportGlobalPose, builder)``: how to build an inform message,
  ``builder(component, presence_vector, **fixed)``; used by ``answer`` (a query answered with a
  report) and by the periodic reports of service connections.
* ``on_node_message(jc.QueryIdentification, handler)``: a message for the node as a whole (the
  discovery of ``ipd.service.discovery``), taken before routing to a component, so it may address
  the node manager (component 1) too, needs no control and is answered at once;
  ``handler(header, message, inbound)`` returns what to send (objects with ``peer``, ``framing``,
  ``message``, ``destination``, ``source``) or None when the message is not for this node.

The endpoint registers RA 3.3's core itself: component control and authority
(``ipd.service.authority``) and service connections (``ipd.service.subscriptions``). The controller
registers the rest (lifecycle, behaviours, tele-operation, status and pose reports).

Readings taken: a command whose header asks for ACK/NAK (ack_nak = 1) is echoed back with
ack_nak = 3 (accepted) or 2 (refused), its data bytes as received (a re-encode would move a negative
scaled value by one LSB); a refusal is also an event with its reason (RA 3.3's ACK/NAK has no field
for a reason, so an OCU reads it from ``/status``'s ``last_refusal``). With an allow-list
(``ipd.service.access``), commands from a sender off it are refused, Set Emergency excepted, and
counted as ``not_allowed``. Both unauthorised refusals (off the allow-list, not in control) are
:meth:`Endpoint.gate`; the service applies the same gate before the tick (:meth:`Endpoint.screen`),
so a flood of them is NAKed and counted without a trace record each.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import jaus_codec as jc
from ipd.service.access import AllowList
from ipd.service.authority import ComponentControl, ControlDecision
from ipd.service.node import Node
from ipd.service.subscriptions import ServiceConnections
from jaus_codec import Address, DecodeError, Header

ACK_NAK_REQUIRED, NAK, ACK = 1, 2, 3
FIRST_QUERY_CODE = 0x2000  # RA 3.3: commands 0x0000-0x1FFF, queries and informs above

NOTED = object()
"""A query handler's answer for a message taken in that gets no reply (a peer's heartbeat)."""


@dataclass(frozen=True, slots=True)
class Inbound:
    """A datagram's JAUS payload as received (framing prefix removed), stamped in controller time."""

    t_received: float
    data: bytes
    peer: str  # "host:port" of the sender
    framing: str = "opc"  # "opc" | "judp" | "raw": replies go back the same way


@dataclass(frozen=True, slots=True)
class Outbound:
    peer: str
    framing: str
    data: bytes  # a whole JAUS message; the transport adds the framing


@dataclass(frozen=True, slots=True)
class Screened:
    """A message the service settles before the tick (:meth:`Endpoint.screen`): ``why`` it is
    dropped (``malformed``, ``unroutable``, ``not_allowed``, ``not_in_control``) and the NAK to
    send at once, if its header asked for one."""

    why: str
    reply: Outbound | None = None


@dataclass
class Request:
    """A decoded, routed message and where it came from."""

    header: Header
    message: jc.Message
    component: int
    inbound: Inbound


CommandHandler = Callable[[Request], "str | None"]
NodeHandler = Callable[[Header, jc.Message, Inbound], "Iterable[Any] | None"]
QueryHandler = Callable[[Request], Any]  # -> jc.Message | None | NOTED
ReportBuilder = Callable[..., jc.Message]  # (component, presence_vector, **fixed) -> report


class Endpoint:
    """One node's JAUS side: the components' control, service connections and the message tables."""

    def __init__(
        self,
        node: Node,
        authority: int,
        tick_hz: float,
        reports: Iterable[tuple[int, int]],
        counters: Counter[str],
        event: Callable[..., None],
        allow: AllowList | None = None,
    ) -> None:
        """``reports``: the (component, inform code) pairs a service connection may carry;
        ``counters`` and ``event`` are the controller's (the trace record's counters and events);
        ``allow``: who may command (None: anyone)."""
        self.node = node
        self.allow = allow
        self.control = {c: ComponentControl[Address](authority) for c in node.components}
        self.connections = ServiceConnections(tick_hz, reports)
        self.counters = counters
        self.event = event
        self.commands: dict[type[jc.Message], CommandHandler] = {}
        self.queries: dict[type[jc.Message], QueryHandler] = {}
        self.reports: dict[type[jc.Message], ReportBuilder] = {}
        self.node_messages: dict[type[jc.Message], NodeHandler] = {}
        self.outbox: list[Outbound] = []
        self.last_refusal: dict[str, Any] | None = None
        self._t = 0.0
        self._sequence = 0
        self._controller_peers: dict[int, tuple[str, str]] = {}  # component -> (peer, framing)
        self._control_moving = False  # a screened-through message may change who is in control
        self._register_core()

    # ------------------------------------------------------------------------------ registration
    def on_command(self, message: type[jc.Message], handler: CommandHandler) -> None:
        self.commands[message] = handler

    def on_query(self, message: type[jc.Message], handler: QueryHandler) -> None:
        self.queries[message] = handler

    def on_report(self, message: type[jc.Message], builder: ReportBuilder) -> None:
        self.reports[message] = builder

    def on_node_message(self, message: type[jc.Message], handler: NodeHandler) -> None:
        self.node_messages[message] = handler

    def answer(
        self,
        query: type[jc.Message],
        report: type[jc.Message],
        components: Sequence[int] | None = None,
        fixed: Callable[[jc.Message], dict[str, Any]] | None = None,
    ) -> None:
        """Answer ``query`` with ``report`` as built now, for ``components`` (None: every hosted
        one), limited to the query's presence vector; ``fixed`` adds fields the query carries
        (the behaviour number of Query Behavior)."""

        def reply(request: Request) -> jc.Message | None:
            if components is not None and request.component not in components:
                return None
            m = request.message
            extra = fixed(m) if fixed is not None else {}
            return self.reports[report](request.component, getattr(m, "presence_vector", None), **extra)

        self.on_query(query, reply)

    # ------------------------------------------------------------------------------------ the tick
    def begin(self, t: float) -> None:
        self._t = t
        self.outbox = []
        self._control_moving = False  # the datagrams screened since the last tick are all here now

    def receive(self, inbox: Sequence[Inbound]) -> list[Request]:
        """Decode and route every datagram; apply commands now, in arrival order; return the queries."""
        queries: list[Request] = []
        for item in inbox:
            request = self._decode(item)
            if request is None:
                continue
            if request.header.command_code >= FIRST_QUERY_CODE:
                queries.append(request)
            else:
                self._command(request)
        return queries

    def answer_queries(self, queries: Sequence[Request]) -> None:
        for request in queries:
            self._query(request)

    def periodic_reports(self, t: float) -> None:
        for sc in self.connections.due(t):
            report, fixed = jc.message_class(sc.command_code)
            message = self.reports[report](sc.component, sc.presence_vector, **fixed)
            self.counters["reports"] += 1
            self.emit(
                sc.peer,
                sc.framing,
                message,
                destination=sc.subscriber,
                source=self.node.address(sc.component),
                service_connection=True,
            )

    # --------------------------------------------------------------------------- receive and route
    def _decode(self, item: Inbound) -> Request | None:
        self.counters["datagrams"] += 1
        try:
            header, message = jc.decode(item.data)
        except DecodeError as exc:
            self.counters["malformed"] += 1
            self.counters[f"malformed:{type(exc).__name__}"] += 1
            self.event("dropped", why="malformed", error=type(exc).__name__, detail=str(exc), peer=item.peer)
            return None
        node_handler = self.node_messages.get(type(message))
        if node_handler is not None:
            self._node_message(node_handler, header, message, item)
            return None
        component = self.node.route(header.destination)
        if component is None:
            self.counters["unroutable"] += 1
            self.event("dropped", why="unroutable", destination=str(header.destination), peer=item.peer)
            return None
        if isinstance(message, jc.Unknown):
            self.counters["unknown"] += 1
            self.event("dropped", why="unknown", command_code=header.command_code, peer=item.peer)
            return None
        self.counters["messages"] += 1
        return Request(header, message, component, item)

    def _node_message(self, handler: NodeHandler, header: Header, message: jc.Message, item: Inbound) -> None:
        sends = handler(header, message, item)
        if sends is None:
            self.counters["unroutable"] += 1
            self.event("dropped", why="unroutable", destination=str(header.destination), peer=item.peer)
            return
        self.counters["messages"] += 1
        for send in sends:
            self.emit(send.peer, send.framing, send.message, destination=send.destination, source=send.source)

    def _command(self, request: Request) -> None:
        handler = self.commands.get(type(request.message))
        if handler is None:
            self.refuse(request, "not a command this component accepts")
            return
        gate = self.gate(request.header, request.message, request.inbound.peer, request.component)
        if gate is not None:
            why, reason = gate
            if why == "not_allowed":
                self.counters["not_allowed"] += 1
            self.refuse(request, reason)
            return
        try:
            reason = handler(request)
        except Exception as exc:  # a bug must not take the tick down: refuse, count, log
            self.counters["errors"] += 1
            reason = f"internal error: {type(exc).__name__}: {exc}"
        if reason:
            self.refuse(request, reason)
        else:
            self.accept(request)

    def gate(
        self, header: Header, message: jc.Message, peer: str, component: int, control_known: bool = True
    ) -> tuple[str, str] | None:
        """Why a command would be refused before its handler runs, as (why, reason): ``not_allowed``
        (``peer`` is off the allow-list; Set Emergency excepted, any OCU may stop the robot) or
        ``not_in_control`` (``ipd.service.authority``); None when it may run. The one home of both
        checks, for the tick (:meth:`_command`) and for the service's screen (:meth:`screen`).
        ``control_known=False``: who is in control may change before the command is applied, so
        only the allow-list is decided."""
        source = header.source
        if (
            self.allow is not None
            and not isinstance(message, jc.SetEmergency)
            and not self.allow.permits(peer, source)
        ):
            return "not_allowed", f"{peer} ({source}) is not on the allow-list"
        control = self.control[component]
        if control_known and not control.allows(source, header.command_code):
            holder = control.controller
            return "not_in_control", "not in control" + (
                f" (held by {holder})" if holder else " (take control first)"
            )
        return None

    def screen(
        self, header: Header, message: jc.Message, data: bytes, peer: str, framing: str, t: float
    ) -> Screened | None:
        """A command the tick would refuse as unauthorised (:meth:`gate`), settled by the service
        before the tick instead: it would change nothing but counters and send only its NAK, and a
        record each would let a flood of them fill the trace. Refused here exactly as the tick
        would refuse it (``last_refusal`` says why; the NAK echoes it at once, with its own sequence
        number, since the node's numbering is the tick's); None for every other message.

        Exact because nothing but the tick changes who is in control, and the tick takes the queued
        datagrams in arrival order: once a message that may change it (a Request Component Control
        that would be granted, a Release from the controller) has gone through, control is no
        longer decided here until the next tick has applied it (:meth:`begin`)."""
        if type(message) in self.node_messages or isinstance(message, jc.Unknown):
            return None
        component = self.node.route(header.destination)
        if component is None or header.command_code >= FIRST_QUERY_CODE or type(message) not in self.commands:
            return None
        gate = self.gate(header, message, peer, component, control_known=not self._control_moving)
        if gate is None:
            self._control_moving = self._control_moving or self._moves_control(header, message, component)
            return None
        why, reason = gate
        self._note_refusal(message, header.source, component, reason, t)
        if header.ack_nak != ACK_NAK_REQUIRED:
            return Screened(why)
        nak = jc.encode(
            self._echo(header, data),
            sequence_number=header.sequence_number,
            destination=header.source,
            source=self.node.address(component),
            ack_nak=NAK,
        )
        return Screened(why, Outbound(peer, framing, nak))

    def _moves_control(self, header: Header, message: jc.Message, component: int) -> bool:
        control = self.control[component]
        if isinstance(message, jc.RequestComponentControl):
            return control.decide(header.source, message.authority_code).granted
        return isinstance(message, jc.ReleaseComponentControl) and control.controller == header.source

    def _query(self, request: Request) -> None:
        name = type(request.message).__name__
        handler = self.queries.get(type(request.message))
        try:
            message = handler(request) if handler is not None else None
        except Exception as exc:  # as for commands: counted and logged, never raised into the tick
            self.counters["errors"] += 1
            self.event("dropped", why="error", message=name, error=f"{type(exc).__name__}: {exc}")
            return
        if message is NOTED:
            return
        if message is None:
            self.counters["unsupported"] += 1
            self.event("dropped", why="unsupported", message=name, component=request.component)
            return
        self.counters["queries"] += 1
        self.send(request, message)

    # --------------------------------------------------------------------------------- ACK and NAK
    def accept(self, request: Request) -> None:
        self.counters["accepted"] += 1
        self.event("accepted", message=type(request.message).__name__, source=str(request.header.source))
        self._ack(request, ACK)

    def refuse(self, request: Request, reason: str) -> None:
        self.counters["refused"] += 1
        refusal = self._note_refusal(
            request.message, request.header.source, request.component, reason, self._t
        )
        self.event("refused", **refusal)
        self._ack(request, NAK)

    def _note_refusal(
        self, message: jc.Message, source: Address, component: int, reason: str, t: float
    ) -> dict[str, Any]:
        refusal = {
            "message": type(message).__name__,
            "source": str(source),
            "component": component,
            "reason": reason,
        }
        self.last_refusal = {**refusal, "t": t}
        return refusal

    def _ack(self, request: Request, code: int) -> None:
        """Echo the command as received with ACK (3) or NAK (2)."""
        if request.header.ack_nak == ACK_NAK_REQUIRED:
            self.send(request, self._echo(request.header, request.inbound.data), ack_nak=code)

    @staticmethod
    def _echo(header: Header, data: bytes) -> jc.Message:
        """The command as received, its data bytes not re-encoded (a re-encode would move a
        negative scaled value by one LSB)."""
        return jc.Unknown(header.command_code, data[jc.HEADER_SIZE :])

    # ------------------------------------------------------------------------------------- sending
    def send(self, request: Request, message: jc.Message, ack_nak: int = 0) -> None:
        """``message`` back to the sender of ``request``, from the component it addressed."""
        self.emit(
            request.inbound.peer,
            request.inbound.framing,
            message,
            destination=request.header.source,
            source=self.node.address(request.component),
            ack_nak=ack_nak,
        )

    def emit(self, peer: str, framing: str, message: jc.Message, **header: Any) -> None:
        self._sequence = (self._sequence + 1) & 0xFFFF
        data = jc.encode(message, sequence_number=self._sequence, **header)
        self.outbox.append(Outbound(peer, framing, data))
        self.counters["sent"] += 1

    # ----------------------------------------------------------- RA 3.3 core: control, connections
    def _register_core(self) -> None:
        self.on_command(jc.SetComponentAuthority, self._set_authority)
        self.on_command(jc.RequestComponentControl, self._request_control)
        self.on_command(jc.ReleaseComponentControl, self._release_control)
        self.on_command(jc.CreateServiceConnection, self._create_connection)
        self.on_command(jc.ActivateServiceConnection, self._activate_connection)
        self.on_command(jc.SuspendServiceConnection, self._suspend_connection)
        self.on_command(jc.TerminateServiceConnection, self._terminate_connection)
        self.on_query(jc.QueryComponentAuthority, self._report_authority)
        self.on_query(jc.QueryComponentControl, self._report_control)
        self.on_query(jc.QueryHeartbeatPulse, lambda request: jc.ReportHeartbeatPulse())
        self.on_query(jc.ReportHeartbeatPulse, self._heartbeat)

    def _set_authority(self, request: Request) -> str | None:
        self.control[request.component].set_authority(request.message.authority_code)
        return None

    def _request_control(self, request: Request) -> str | None:
        control = self.control[request.component]
        decision: ControlDecision[Address] = control.request(
            request.header.source, request.message.authority_code
        )
        if decision.preempted is not None:
            self._notify_preempted(request.component, decision.preempted)
        if decision.granted:
            self._controller_peers[request.component] = (request.inbound.peer, request.inbound.framing)
        if decision.reply == "confirm":
            self.send(request, jc.ConfirmComponentControl(response_code=decision.response_code))
        else:
            self.send(request, jc.RejectComponentControl())
        self.event(
            "control",
            component=request.component,
            source=str(request.header.source),
            authority=request.message.authority_code,
            granted=decision.granted,
            reason=decision.reason,
        )
        return None if decision.granted else decision.reason

    def _release_control(self, request: Request) -> str | None:
        if self.control[request.component].release(request.header.source):
            self._controller_peers.pop(request.component, None)
            source = str(request.header.source)
            self.event("control", component=request.component, source=source, released=True)
            return None
        return "not the controller"

    def _notify_preempted(self, component: int, controller: Address) -> None:
        """Reject Component Control to a controller that lost control to a higher authority
        (RA 3.3), sent to the peer it took control from."""
        self.event("preempted", component=component, controller=str(controller))
        peer = self._controller_peers.pop(component, None)
        if peer is not None:
            self.emit(
                peer[0],
                peer[1],
                jc.RejectComponentControl(),
                destination=controller,
                source=self.node.address(component),
            )

    def _report_authority(self, request: Request) -> jc.Message:
        return jc.ReportComponentAuthority(authority_code=self.control[request.component].authority)

    def _report_control(self, request: Request) -> jc.Message:
        control = self.control[request.component]
        a = control.controller or Address()
        return jc.ReportComponentControl(
            subsystem_id=a.subsystem,
            node_id=a.node,
            component_id=a.component,
            instance_id=a.instance,
            authority_code=control.controller_authority if control.controller else 0,
        )

    def _heartbeat(self, request: Request) -> object:
        self.counters["heartbeats"] += 1  # a peer's liveness pulse: noted, never answered
        return NOTED

    def _create_connection(self, request: Request) -> str | None:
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
        self.send(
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

    def _activate_connection(self, request: Request) -> str | None:
        m = request.message
        ok = self.connections.activate(self._t, m.command_code, m.instance_id, request.header.source)
        return None if ok else "no such service connection"

    def _suspend_connection(self, request: Request) -> str | None:
        m = request.message
        ok = self.connections.suspend(m.command_code, m.instance_id, request.header.source)
        return None if ok else "no such service connection"

    def _terminate_connection(self, request: Request) -> str | None:
        m = request.message
        ok = self.connections.terminate(m.command_code, m.instance_id, request.header.source)
        return None if ok else "no such service connection"
