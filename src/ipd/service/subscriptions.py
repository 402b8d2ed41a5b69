"""Service connections (JAUS RA 3.3 core: Create / Confirm / Activate / Suspend / Terminate
Service Connection): an OCU subscribes to an inform message at a rate and is sent it periodically.

Readings of RA 3.3 as OpenJAUS 3.3's scManager applies them: a connection is active when created;
the confirmed rate is the requested rate capped at the tick rate (a report cannot be fresher than
the tick that makes it); response codes are those of ``confirmServiceConnectionMessage.h``. The
schedule is driven by the controller's clock ``t`` (no wall clock): report n of a connection is
due at ``t_created + n / rate``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

SC_SUCCESSFUL = 0
SC_NODE_NOT_CAPABLE = 1
SC_COMPONENT_NOT_CAPABLE = 2
SC_INSUFFICIENT_AUTHORITY = 3
SC_CONNECTION_REFUSED = 4
SC_INVALID_PARAMETER = 5
SC_COMMAND_NOT_SUPPORTED = 6

MAX_CONNECTIONS = 64
_EPS = 1e-9


@dataclass
class ServiceConnection:
    """One subscription: who gets which report, where, how often."""

    instance_id: int
    component: int  # the hosted component that provides the report
    command_code: int  # the inform message (e.g. 0x5FF2 Report Behavior 1)
    rate_hz: float
    presence_vector: int
    subscriber: Any  # the subscriber's JAUS address
    peer: str  # "host:port" the reports go to
    framing: str  # "opc" | "raw", as the subscriber used
    t_created: float
    active: bool = True
    sent: int = 0  # reports sent so far (also the service connection's sequence number)

    def due(self, t: float) -> bool:
        return self.active and t + _EPS >= self.t_created + (self.sent + 1) / self.rate_hz


@dataclass(frozen=True, slots=True)
class Confirmation:
    """The fields of the Confirm Service Connection reply."""

    command_code: int
    instance_id: int
    confirmed_periodic_update_rate_hz: float
    response_code: int


class ServiceConnections:
    """The connections one node provides; instance ids are unique per command code (1..255)."""

    def __init__(self, max_rate_hz: float, supported: Iterable[tuple[int, int]]) -> None:
        """``supported``: (component id, inform command code) pairs this node can report."""
        self.max_rate_hz = max_rate_hz
        self.supported = frozenset(supported)  # a report may come from more than one component
        self.connections: dict[tuple[int, int], ServiceConnection] = {}

    def create(
        self,
        t: float,
        component: int,
        command_code: int,
        rate_hz: float,
        presence_vector: int,
        subscriber: Any,
        peer: str,
        framing: str,
    ) -> tuple[Confirmation, ServiceConnection | None]:
        if (component, command_code) not in self.supported:
            return Confirmation(command_code, 0, 0.0, SC_COMPONENT_NOT_CAPABLE), None
        if not rate_hz > 0:
            return Confirmation(command_code, 0, 0.0, SC_INVALID_PARAMETER), None
        for sc in self.connections.values():  # the same subscriber asking again updates its connection
            if sc.command_code == command_code and sc.subscriber == subscriber:
                sc.rate_hz = min(rate_hz, self.max_rate_hz)
                sc.presence_vector, sc.peer, sc.framing = presence_vector, peer, framing
                sc.t_created, sc.sent, sc.active = t, 0, True
                return Confirmation(command_code, sc.instance_id, sc.rate_hz, SC_SUCCESSFUL), sc
        used = {iid for code, iid in self.connections if code == command_code}
        free = next((i for i in range(1, 256) if i not in used), None)
        if free is None or len(self.connections) >= MAX_CONNECTIONS:
            return Confirmation(command_code, 0, 0.0, SC_CONNECTION_REFUSED), None
        rate = min(rate_hz, self.max_rate_hz)
        sc = ServiceConnection(
            free, component, command_code, rate, presence_vector, subscriber, peer, framing, t
        )
        self.connections[(command_code, free)] = sc
        return Confirmation(command_code, free, rate, SC_SUCCESSFUL), sc

    def _find(self, command_code: int, instance_id: int, subscriber: Any) -> ServiceConnection | None:
        sc = self.connections.get((command_code, instance_id))
        return sc if sc is not None and sc.subscriber == subscriber else None

    def activate(self, t: float, command_code: int, instance_id: int, subscriber: Any) -> bool:
        sc = self._find(command_code, instance_id, subscriber)
        if sc is None:
            return False
        if not sc.active:
            sc.active, sc.t_created, sc.sent = True, t, 0
        return True

    def suspend(self, command_code: int, instance_id: int, subscriber: Any) -> bool:
        sc = self._find(command_code, instance_id, subscriber)
        if sc is None:
            return False
        sc.active = False
        return True

    def terminate(self, command_code: int, instance_id: int, subscriber: Any) -> bool:
        sc = self._find(command_code, instance_id, subscriber)
        if sc is None:
            return False
        del self.connections[(command_code, instance_id)]
        return True

    def due(self, t: float) -> Iterator[ServiceConnection]:
        """Connections with a report due at ``t``; each is counted as sent (one report per tick at
        most: a connection that fell behind skips the missed reports rather than bursting)."""
        for sc in list(self.connections.values()):
            if sc.due(t):
                sc.sent = max(sc.sent + 1, int((t + _EPS - sc.t_created) * sc.rate_hz))
                yield sc

    def snapshot(self) -> list[dict[str, Any]]:
        return [
            {
                "instance_id": sc.instance_id,
                "command_code": sc.command_code,
                "rate_hz": sc.rate_hz,
                "subscriber": str(sc.subscriber),
                "peer": sc.peer,
                "active": sc.active,
                "sent": sc.sent,
            }
            for sc in self.connections.values()
        ]
