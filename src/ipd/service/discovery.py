"""How a JAUS system finds this node and learns what it holds: RA 3.3 discovery as OpenJAUS 3.3 does it.

An OpenJAUS node manager sends only to subsystems it has heard from (its address table is filled from
received datagrams), so the node speaks first: a Report Heartbeat Pulse once a second from its node
manager address (component 1) to the JAUS multicast group and to every configured or known peer.
A node manager that hears it asks, in this order (OpenJAUS ``NodeManagerComponent``): Query
Identification (subsystem) of the heartbeat's source, Query Configuration (subsystem) with a Create
Event for its changes, Query Identification (node) of component 1 of each node, then Query
Identification (component) and Query Services of every component listed. This module answers all of
them for the node's one node, and keeps the events it confirmed: a configuration change (the node
shutting down) sends each subscriber an Event carrying the new Report Configuration, and nothing is
sent otherwise.

Pure like the controller: time comes in as ``t``; what to send comes back as :class:`Send` values the
endpoint encodes, sends and records in the trace like every other outbound datagram.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import jaus_codec as jc
from ipd.service.hostport import host_port_text, parse_host_port
from ipd.service.node import BROADCAST, GLOBAL_POSE_SENSOR, IPD, PRIMITIVE_DRIVER, Node
from jaus_codec import Address, Header
from jaus_codec.dynamic import (
    CONFIGURATION_NODE,
    CONFIGURATION_SUBSYSTEM,
    EVENT_CONNECTION_REFUSED,
    EVENT_INVALID,
    EVENT_MESSAGE_UNSUPPORTED,
    EVENT_SUCCESSFUL,
    IDENTIFY_COMPONENT,
    IDENTIFY_NODE,
    IDENTIFY_SUBSYSTEM,
    ComponentInstance,
    NodeConfiguration,
    Service,
    ServiceMessage,
)
from jaus_codec.framing import MULTICAST_GROUP, UDP_PORT

NODE_MANAGER = 1  # RA 3.3 / OpenJAUS JAUS_NODE_MANAGER: where node-level queries go
NODE_MANAGER_INSTANCE = 1  # OpenJAUS addresses a node manager as instance 1, always
HEARTBEAT_PERIOD_S = 1.0
"""OpenJAUS ``generateHeartbeats`` pulses at 1 Hz and its system tree drops a subsystem silent for
5 s, so one a second leaves four lost datagrams of margin."""
SUBSYSTEM_TYPE_VEHICLE = 10001  # RA 3.3 Report Identification type: 10001.. vehicle
NODE_TYPE = 40001  # RA 3.3 Report Identification type: 40001.. node
MAX_KNOWN_PEERS = 32
"""Node managers heard from that also get heartbeats, the oldest forgotten first: bounded memory
against a flood of spoofed sources, and far more than the few OCU node managers one robot serves."""
MAX_EVENTS = 256  # event IDs are one byte

DEFAULT_COMPONENT_NAMES: Mapping[int, str] = {
    NODE_MANAGER: "Node Manager",
    PRIMITIVE_DRIVER: "Primitive Driver",
    GLOBAL_POSE_SENSOR: "Global Pose Sensor",
    IPD: "Intelligent Primitive Driver",
}
#: The messages a peer sends only while discovering: they make it a known peer (heartbeats go to it).
DISCOVERY_INPUTS = (
    jc.ReportHeartbeatPulse,
    jc.QueryIdentification,
    jc.QueryConfiguration,
    jc.QueryServices,
    jc.CreateEvent,
    jc.CancelEvent,
)
_FRAMINGS = ("opc", "judp", "raw")


def _sm(cls: type[jc.Message], pv: int = 0, code: int | None = None) -> ServiceMessage:
    return ServiceMessage(cls.COMMAND_CODE if code is None else code, pv)


#: RA 3.3 Report Services, per component: the core service (type 0) every hosted component offers,
#: then the component's own. Codes come from the codec's classes; presence vectors are the fields
#: the node uses (SetWrenchEffort: linear X and rotational Z, thesis 3.2.1; SetBehavior parameters
#: 1-3 and 5, table 3-6; aux actuators 5 and 6, 3.2.2). ``tests/service/test_discovery.py`` checks
#: it against what the controller accepts and answers, so the two cannot drift apart.
CORE_SERVICE = Service(
    0,
    inputs=tuple(
        _sm(c)
        for c in (
            jc.SetComponentAuthority,
            jc.Shutdown,
            jc.Standby,
            jc.Resume,
            jc.Reset,
            jc.SetEmergency,
            jc.ClearEmergency,
            jc.CreateServiceConnection,
            jc.ActivateServiceConnection,
            jc.SuspendServiceConnection,
            jc.TerminateServiceConnection,
            jc.RequestComponentControl,
            jc.ReleaseComponentControl,
            jc.QueryComponentAuthority,
            jc.QueryComponentStatus,
            jc.QueryComponentControl,
            jc.QueryHeartbeatPulse,
            jc.QueryIdentification,
            jc.QueryConfiguration,
            jc.QueryServices,
            jc.CreateEvent,
            jc.CancelEvent,
        )
    ),
    outputs=tuple(
        _sm(c)
        for c in (
            jc.ConfirmServiceConnection,
            jc.ConfirmComponentControl,
            jc.RejectComponentControl,
            jc.ReportComponentAuthority,
            jc.ReportComponentStatus,
            jc.ReportComponentControl,
            jc.ReportHeartbeatPulse,
            jc.ReportIdentification,
            jc.ReportConfiguration,
            jc.ReportServices,
            jc.ConfirmEventRequest,
            jc.Event,
        )
    ),
)
_WRENCH_PV = 0b100001  # propulsive linear X (bit 0), rotational Z (bit 5)
_POSE_PV = 0b11100000  # pitch, yaw (bits 5, 6) and attitude RMS (bit 7): what the compass gives
_AUX_PV = 0b110000  # aux actuators 5 and 6 (front and rear track)
_SET_BEHAVIOR_PV = 0b10111  # parameters 1, 2, 3 and 5
_REPORT_BEHAVIOR_PV = 0b111111  # parameters 1-6
BEHAVIORS = (1, 2)  # ascend, descend (thesis table 3-1)
COMPONENT_SERVICES: Mapping[int, Service] = {
    PRIMITIVE_DRIVER: Service(
        PRIMITIVE_DRIVER,
        inputs=(_sm(jc.SetWrenchEffort, _WRENCH_PV), _sm(jc.QueryWrenchEffort, _WRENCH_PV)),
        outputs=(_sm(jc.ReportWrenchEffort, _WRENCH_PV),),
    ),
    GLOBAL_POSE_SENSOR: Service(
        GLOBAL_POSE_SENSOR,
        inputs=(_sm(jc.QueryGlobalPose, _POSE_PV),),
        outputs=(_sm(jc.ReportGlobalPose, _POSE_PV),),
    ),
    IPD: Service(
        IPD,
        inputs=(
            _sm(jc.SetAuxiliaryActuators, _AUX_PV),
            _sm(jc.QueryAuxiliaryActuators, _AUX_PV),
            *(_sm(jc.SetBehavior, _SET_BEHAVIOR_PV, jc.SetBehavior.CODE_BASE + b) for b in BEHAVIORS),
            *(_sm(jc.QueryBehavior, _REPORT_BEHAVIOR_PV, jc.QueryBehavior.CODE_BASE + b) for b in BEHAVIORS),
            _sm(jc.QueryGlobalPose, _POSE_PV),
        ),
        outputs=(
            _sm(jc.ReportAuxiliaryActuators, _AUX_PV),
            *(
                _sm(jc.ReportBehavior, _REPORT_BEHAVIOR_PV, jc.ReportBehavior.CODE_BASE + b)
                for b in BEHAVIORS
            ),
            _sm(jc.ReportGlobalPose, _POSE_PV),
        ),
    ),
}


def services_of(component: int) -> tuple[Service, ...]:
    """Report Services of a hosted component (the node manager address offers the core only)."""
    own = COMPONENT_SERVICES.get(component)
    return (CORE_SERVICE, own) if own is not None else (CORE_SERVICE,)


# ------------------------------------------------------------------------------------------- config
@dataclass(frozen=True)
class Identity:
    """The names Report Identification gives (config ``[jaus]`` ``subsystem_name`` / ``node_name``)."""

    subsystem: str = "Andros"
    node: str = "IPD node"
    components: Mapping[int, str] = field(default_factory=lambda: dict(DEFAULT_COMPONENT_NAMES))

    def component(self, component: int) -> str:
        return self.components.get(component) or DEFAULT_COMPONENT_NAMES.get(
            component, f"Component {component}"
        )


@dataclass(frozen=True)
class Peer:
    """Where heartbeats go: ``HOST:PORT`` (OPC and JUDP until the peer is heard, then its framing),
    or ``opc://``, ``judp://``, ``raw://HOST:PORT`` for one framing."""

    host: str
    port: int
    framing: str | None = None

    @property
    def text(self) -> str:
        return host_port_text(self.host, self.port)

    @classmethod
    def parse(cls, text: str) -> Peer:
        framing = None
        if "://" in text:
            framing, _, text = text.partition("://")
            if framing not in _FRAMINGS:
                raise ValueError(f"peer framing must be one of {', '.join(_FRAMINGS)}, got {framing!r}")
        host, port = parse_host_port(text, lowest_port=1)  # a peer listens on a port of its own
        return cls(host, port, framing)


@dataclass(frozen=True)
class DiscoveryConfig:
    """What the node needs to be found; recorded in the trace header so replay rebuilds it."""

    identity: Identity = field(default_factory=Identity)
    peers: tuple[Peer, ...] = ()
    multicast: bool = False  # join and pulse 224.1.0.1:3794 (a loopback bind has no multicast)

    def to_json(self) -> dict[str, Any]:
        return {
            "subsystem_name": self.identity.subsystem,
            "node_name": self.identity.node,
            "component_names": {str(k): v for k, v in sorted(self.identity.components.items())},
            "peers": [(f"{p.framing}://" if p.framing else "") + p.text for p in self.peers],
            "multicast": self.multicast,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> DiscoveryConfig:
        names = {int(k): str(v) for k, v in dict(data.get("component_names", {})).items()}
        return cls(
            Identity(
                str(data.get("subsystem_name", "Andros")), str(data.get("node_name", "IPD node")), names
            ),
            tuple(Peer.parse(p) for p in data.get("peers", ())),
            bool(data.get("multicast", False)),
        )


# ------------------------------------------------------------------------------------------ sending
@dataclass(frozen=True, slots=True)
class Send:
    """One message for the endpoint to encode and send."""

    peer: str
    framing: str
    message: jc.Message
    destination: Address
    source: Address


@dataclass(frozen=True, slots=True)
class Received:
    """A decoded discovery message and where it came from."""

    header: Header
    message: jc.Message
    peer: str
    framing: str


@dataclass
class _Subscription:
    subscriber: Address
    peer: str
    framing: str
    query_field: int
    request_id: int


Handler = Callable[[Received], list[Send]]


class Discovery:
    """Heartbeats, identification, configuration, services and configuration events of one node."""

    def __init__(self, node: Node, config: DiscoveryConfig | None = None) -> None:
        self.node = node
        self.config = config or DiscoveryConfig()
        self.counters: dict[str, int] = {"heartbeats_sent": 0, "discovery_replies": 0, "events_sent": 0}
        self._next_pulse: int | None = None  # index of the next heartbeat second
        self._known: OrderedDict[str, str] = OrderedDict()  # peer -> framing it used
        self._events: dict[int, _Subscription] = {}
        self._event_sequence = 0

    # -------------------------------------------------------------------------------- addresses
    @property
    def node_manager(self) -> Address:
        return Address(self.node.subsystem, self.node.node, NODE_MANAGER, NODE_MANAGER_INSTANCE)

    def answers_for(self, destination: Address) -> int | None:
        """The component (a hosted one or the node manager, 1) a discovery message for
        ``destination`` is answered by, or None when it is not this node's."""
        if destination.subsystem not in (self.node.subsystem, BROADCAST):
            return None
        if destination.node not in (self.node.node, BROADCAST):
            return None
        if destination.component in (NODE_MANAGER, BROADCAST):
            return NODE_MANAGER if destination.instance in (NODE_MANAGER_INSTANCE, BROADCAST) else None
        if destination.component in self.node.components and destination.instance in (
            self.node.instance,
            BROADCAST,
        ):
            return destination.component
        return None

    def _address(self, component: int) -> Address:
        return self.node_manager if component == NODE_MANAGER else self.node.address(component)

    # ------------------------------------------------------------------------------- heartbeats
    def on_tick(self, t: float) -> list[Send]:
        """Heartbeats due at ``t``: one per period, on the first tick of each period (t = 0, 1, 2 s)."""
        index = math.floor(t / HEARTBEAT_PERIOD_S + 1e-9)
        if self._next_pulse is not None and index < self._next_pulse:
            return []
        self._next_pulse = index + 1
        pulse = jc.ReportHeartbeatPulse()
        # As OpenJAUS addresses its own: every subsystem and node, their node manager (1.1).
        to = Address(BROADCAST, BROADCAST, NODE_MANAGER, NODE_MANAGER_INSTANCE)
        sends: list[Send] = []
        targets: dict[str, tuple[str, ...]] = {}
        if self.config.multicast:
            targets[f"{MULTICAST_GROUP}:{UDP_PORT}"] = ("opc", "judp")
        for peer in self.config.peers:
            known = self._known.get(peer.text)
            targets[peer.text] = (peer.framing,) if peer.framing else (known,) if known else ("opc", "judp")
        for text, framing in self._known.items():
            targets.setdefault(text, (framing,))
        for text, framings in targets.items():
            for framing in framings:
                sends.append(Send(text, framing, pulse, to, self.node_manager))
        self.counters["heartbeats_sent"] += len(sends)
        return sends

    def heard(self, peer: str, framing: str) -> None:
        """A discovering peer (a node manager) spoke: it gets heartbeats from now on."""
        self._known.pop(peer, None)
        self._known[peer] = framing
        while len(self._known) > MAX_KNOWN_PEERS:
            self._known.popitem(last=False)

    @property
    def known_peers(self) -> list[str]:
        return list(self._known)

    # ---------------------------------------------------------------------------------- queries
    def handlers(self) -> dict[type[jc.Message], Handler]:
        """Message class -> handler, for the endpoint to register."""
        return {
            jc.ReportHeartbeatPulse: self._on_heartbeat,
            jc.QueryIdentification: self._on_query_identification,
            jc.QueryConfiguration: self._on_query_configuration,
            jc.QueryServices: self._on_query_services,
            jc.CreateEvent: self._on_create_event,
            jc.CancelEvent: self._on_cancel_event,
        }

    def handle(self, received: Received) -> list[Send] | None:
        """Answer a discovery message; None when it is not one (or not for this node)."""
        handler = self.handlers().get(type(received.message))
        if handler is None or self.answers_for(received.header.destination) is None:
            return None
        self.heard(received.peer, received.framing)
        sends = handler(received)
        self.counters["discovery_replies"] += len(sends)
        return sends

    def _reply(self, received: Received, message: jc.Message) -> Send:
        component = self.answers_for(received.header.destination)
        assert component is not None
        return Send(
            received.peer, received.framing, message, received.header.source, self._address(component)
        )

    def _on_heartbeat(self, received: Received) -> list[Send]:
        return []  # a peer's pulse: it is now known, and gets ours

    def identification(self, query_type: int, component: int) -> jc.ReportIdentification | None:
        """Report Identification for a query type asked of ``component`` (None: not answered, as
        OpenJAUS does not answer system identity either)."""
        ident = self.config.identity
        if query_type == IDENTIFY_SUBSYSTEM:
            return jc.ReportIdentification(IDENTIFY_SUBSYSTEM, 0, SUBSYSTEM_TYPE_VEHICLE, ident.subsystem)
        if query_type == IDENTIFY_NODE:
            return jc.ReportIdentification(IDENTIFY_NODE, 0, NODE_TYPE, ident.node)
        if query_type == IDENTIFY_COMPONENT:
            return jc.ReportIdentification(IDENTIFY_COMPONENT, 0, 0, ident.component(component))
        return None

    def _on_query_identification(self, received: Received) -> list[Send]:
        component = self.answers_for(received.header.destination)
        report = self.identification(received.message.query_type, component or NODE_MANAGER)
        return [self._reply(received, report)] if report is not None else []

    def configuration(self, query_field: int, *, offline: bool = False) -> jc.ReportConfiguration | None:
        """The node and its components (33, 38, 99 with their instance) at either level; ``offline``
        gives the empty report by which OpenJAUS says a node or subsystem has gone."""
        node = NodeConfiguration(
            self.node.node,
            () if offline else tuple(ComponentInstance(c, self.node.instance) for c in self.node.components),
        )
        if query_field == CONFIGURATION_SUBSYSTEM:
            return jc.ReportConfiguration(nodes=() if offline else (node,))
        if query_field == CONFIGURATION_NODE:
            return jc.ReportConfiguration(nodes=(node,))
        return None

    def _on_query_configuration(self, received: Received) -> list[Send]:
        report = self.configuration(received.message.query_field)
        return [self._reply(received, report)] if report is not None else []

    def _on_query_services(self, received: Received) -> list[Send]:
        component = self.answers_for(received.header.destination) or NODE_MANAGER
        return [self._reply(received, jc.ReportServices(services=services_of(component)))]

    # ----------------------------------------------------------------------------------- events
    def _on_create_event(self, received: Received) -> list[Send]:
        m: jc.CreateEvent = received.message
        confirm = {"request_id": m.request_id, "message_code": m.report_message_code}
        if m.report_message_code != jc.ReportConfiguration.COMMAND_CODE:
            # As OpenJAUS's node manager: only configuration-change events are supported.
            return [
                self._reply(
                    received, jc.ConfirmEventRequest(**confirm, response_code=EVENT_MESSAGE_UNSUPPORTED)
                )
            ]
        query = m.query_message or b""
        if len(query) != 1 or query[0] not in (CONFIGURATION_SUBSYSTEM, CONFIGURATION_NODE):
            return [self._reply(received, jc.ConfirmEventRequest(**confirm, response_code=EVENT_INVALID))]
        source = received.header.source
        event_id = next(
            (k for k, s in self._events.items() if s.subscriber == source and s.query_field == query[0]), None
        )
        if event_id is None:
            event_id = next((k for k in range(MAX_EVENTS) if k not in self._events), None)
        if event_id is None:
            return [
                self._reply(
                    received, jc.ConfirmEventRequest(**confirm, response_code=EVENT_CONNECTION_REFUSED)
                )
            ]
        self._events[event_id] = _Subscription(
            source, received.peer, received.framing, query[0], m.request_id
        )
        return [
            self._reply(
                received, jc.ConfirmEventRequest(**confirm, event_id=event_id, response_code=EVENT_SUCCESSFUL)
            )
        ]

    def _on_cancel_event(self, received: Received) -> list[Send]:
        m: jc.CancelEvent = received.message
        sub = self._events.get(m.event_id) if m.event_id is not None else None
        if sub is not None and sub.subscriber == received.header.source:
            del self._events[m.event_id]
        return []

    @property
    def events(self) -> dict[int, tuple[str, int]]:
        """Event ID -> (subscriber address, query field), for the status page and tests."""
        return {k: (str(s.subscriber), s.query_field) for k, s in sorted(self._events.items())}

    def configuration_changed(self, *, offline: bool) -> list[Send]:
        """An Event to every subscriber with the configuration as it now is (``offline``: the node
        is going away, the empty report). The node's components are fixed while it runs, so this
        is called once, when it shuts down."""
        sends = []
        for event_id, sub in sorted(self._events.items()):
            report = self.configuration(sub.query_field, offline=offline)
            assert report is not None
            self._event_sequence = (self._event_sequence + 1) & 0xFF
            event = jc.Event(
                event_id=event_id,
                report_message_code=jc.ReportConfiguration.COMMAND_CODE,
                event_sequence_number=self._event_sequence,
                report_data=jc.encode_data(report),
            )
            sends.append(Send(sub.peer, sub.framing, event, sub.subscriber, self.node_manager))
        self.counters["events_sent"] += len(sends)
        return sends


def parse_peers(texts: Iterable[str]) -> tuple[Peer, ...]:
    """Config ``[jaus] peers`` -> Peer tuple (ValueError with a one-line reason)."""
    return tuple(Peer.parse(t) for t in texts)
