"""Component control and authority (JAUS RA 3.3 core: Request/Release/Confirm/Reject Component
Control, Set/Query/Report Component Authority), one ``ComponentControl`` per hosted component.

The rules follow RA 3.3 as its reference implementation, OpenJAUS 3.3, applies them:

* No controller: a request whose authority code is at least the component's own authority is
  confirmed (response code 0, CONTROL_ACCEPTED); a lower one gets Confirm with response code 2
  (INSUFFICIENT_AUTHORITY).
* A controller holds control: the same source re-requesting is confirmed again; a request of
  strictly higher authority takes control (the old controller is sent Reject Component Control,
  the new one Confirm); an equal or lower one is sent Reject Component Control.
* Release from the controller frees the component; from anyone else it is ignored.

Gate on commands, stricter than OpenJAUS (which lets any source command an uncontrolled
component): a rejectable command is accepted only from the component's controller, so an OCU
must take control first (``ipd send`` does). Queries, service connections, heartbeats and
Set Emergency are never gated: any OCU that can see the robot may stop it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

A = TypeVar("A")  # an address value object (jaus_codec.Address); compared by equality only

CONTROL_ACCEPTED = 0
CONTROL_NOT_AVAILABLE = 1
INSUFFICIENT_AUTHORITY = 2

# Codes (RA 3.3) that a component not in control may always send.
SET_EMERGENCY = 0x0006
REQUEST_COMPONENT_CONTROL = 0x000D
RELEASE_COMPONENT_CONTROL = 0x000E
_SERVICE_CONNECTION = range(0x0008, 0x000D)  # create, confirm, activate, suspend, terminate


def is_rejectable(command_code: int) -> bool:
    """True for command-class messages (0x0000-0x1FFF) that need control of the component."""
    if command_code >= 0x2000:
        return False  # query 0x2000-0x3FFF, inform 0x4000-0x5FFF, experimental: never gated
    if command_code in (SET_EMERGENCY, REQUEST_COMPONENT_CONTROL, RELEASE_COMPONENT_CONTROL):
        return False
    return command_code not in _SERVICE_CONNECTION


@dataclass(frozen=True, slots=True)
class ControlDecision(Generic[A]):
    """What a Request Component Control leads to: ``confirm`` (with ``response_code``) or
    ``reject`` to the requester, and maybe a Reject to a controller that lost control."""

    granted: bool
    reply: str  # "confirm" | "reject"
    response_code: int = CONTROL_ACCEPTED
    preempted: A | None = None
    reason: str = ""


class ComponentControl(Generic[A]):
    """Who controls one component, and with what authority."""

    def __init__(self, authority: int = 0) -> None:
        self.authority = authority
        self.controller: A | None = None
        self.controller_authority = 0

    def decide(self, source: A, authority: int) -> ControlDecision[A]:
        """What a Request Component Control from ``source`` would lead to now; changes nothing (the
        service screens commands before the tick with it, ``Endpoint.screen``)."""
        if self.controller is None:
            if authority < self.authority:
                return ControlDecision(
                    False, "confirm", INSUFFICIENT_AUTHORITY, reason="authority below the component's"
                )
            return ControlDecision(True, "confirm", CONTROL_ACCEPTED, reason="granted")
        if source == self.controller:
            return ControlDecision(True, "confirm", CONTROL_ACCEPTED, reason="re-granted")
        if authority > self.controller_authority:
            return ControlDecision(
                True, "confirm", CONTROL_ACCEPTED, preempted=self.controller, reason="preempted"
            )
        return ControlDecision(
            False, "reject", reason="controlled by a component of equal or higher authority"
        )

    def request(self, source: A, authority: int) -> ControlDecision[A]:
        decision = self.decide(source, authority)
        if decision.granted:
            self.controller, self.controller_authority = source, authority
        return decision

    def release(self, source: A) -> bool:
        """True when ``source`` held control and has given it up."""
        if self.controller is None or source != self.controller:
            return False
        self.controller, self.controller_authority = None, 0
        return True

    def allows(self, source: A, command_code: int) -> bool:
        """May ``source`` send this command now? Non-rejectable codes are always allowed."""
        return not is_rejectable(command_code) or (self.controller is not None and source == self.controller)

    def set_authority(self, authority: int) -> None:
        """Set Component Authority: the authority this component itself has (0-255)."""
        self.authority = authority
