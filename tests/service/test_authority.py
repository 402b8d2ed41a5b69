"""Component control and authority (RA 3.3 as OpenJAUS 3.3 applies it)."""

from __future__ import annotations

from ipd.service.authority import (
    CONTROL_ACCEPTED,
    INSUFFICIENT_AUTHORITY,
    ComponentControl,
    is_rejectable,
)

OCU1, OCU2, OCU3 = "2.1.40.1", "3.1.40.1", "4.1.40.1"


def test_first_request_is_granted_and_gates_commands():
    c = ComponentControl[str]()
    assert not c.allows(OCU1, 0x1FF2)  # no controller: commands need control
    d = c.request(OCU1, 5)
    assert d.granted and d.reply == "confirm" and d.response_code == CONTROL_ACCEPTED
    assert c.allows(OCU1, 0x1FF2)
    assert not c.allows(OCU2, 0x1FF2)


def test_lower_or_equal_authority_is_rejected_and_keeps_the_controller():
    c = ComponentControl[str]()
    c.request(OCU1, 5)
    for authority in (4, 5):
        d = c.request(OCU2, authority)
        assert not d.granted and d.reply == "reject"
    assert c.controller == OCU1


def test_higher_authority_preempts():
    c = ComponentControl[str]()
    c.request(OCU1, 5)
    d = c.request(OCU2, 6)
    assert d.granted and d.preempted == OCU1
    assert c.controller == OCU2 and not c.allows(OCU1, 0x0003)


def test_reaccept_and_release():
    c = ComponentControl[str]()
    c.request(OCU1, 5)
    assert c.request(OCU1, 3).granted  # the controller asking again
    assert not c.release(OCU2)
    assert c.release(OCU1)
    assert c.controller is None
    assert c.request(OCU3, 0).granted


def test_component_authority_floor():
    c = ComponentControl[str](authority=4)
    d = c.request(OCU1, 3)
    assert not d.granted and d.reply == "confirm" and d.response_code == INSUFFICIENT_AUTHORITY
    c.set_authority(2)
    assert c.request(OCU1, 3).granted


def test_what_is_gated():
    assert is_rejectable(0x0003)  # Standby
    assert is_rejectable(0x1FF2)  # Set Behavior 1
    assert is_rejectable(0x0405)  # Set Wrench Effort
    assert not is_rejectable(0x0006)  # Set Emergency: anyone may stop the robot
    assert not is_rejectable(0x000D) and not is_rejectable(0x000E)
    assert not is_rejectable(0x0008)  # service connections
    assert not is_rejectable(0x2002) and not is_rejectable(0x4202)
    c = ComponentControl[str]()
    assert c.allows(OCU2, 0x0006) and c.allows(OCU2, 0x3FF2)
