"""Issue 14, item 3: unauthorised commands are settled before the tick, exactly as the tick would.

The service drops a command from a sender off the allow-list or not in control before the tick
(``Controller.screen`` through ``DatagramQueue``), NAKs it at once and keeps only a count and a
sample in the trace. That is sound only if the screen refuses exactly what the tick would refuse and
the tick, given what is left, decides exactly as it would have with everything. Hypothesis drives
batches of control requests, releases, commands and queries from three OCUs through two real
controllers, one fed every datagram, one fed what the screen lets through, and compares them.
"""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.access import AllowList
from ipd.service.controller import NAK, Controller, Inbound
from ipd.service.server import DatagramQueue

IPD = jc.Address(1, 1, 99, 1)
PD = jc.Address(1, 1, 33, 1)
# Two OCUs on the allowed network and one off it.
OCUS = {
    "a": (jc.Address(2, 1, 40, 1), ("10.0.0.1", 4001)),
    "b": (jc.Address(3, 1, 40, 1), ("10.0.0.2", 4002)),
    "c": (jc.Address(4, 1, 40, 1), ("192.168.7.9", 4003)),
}
ALLOW = AllowList.parse(["10.0.0.0/8"])
UNAUTHORISED = ("not in control", "is not on the allow-list")

MESSAGES = [
    lambda: jc.RequestComponentControl(authority_code=3),
    lambda: jc.RequestComponentControl(authority_code=6),
    lambda: jc.RequestComponentControl(authority_code=9),
    jc.ReleaseComponentControl,
    jc.Standby,
    jc.Resume,
    lambda: jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=0.0),
    jc.QueryComponentStatus,
    jc.SetEmergency,
    jc.ClearEmergency,
]

datagrams = st.tuples(
    st.sampled_from(sorted(OCUS)),
    st.integers(0, len(MESSAGES) - 1),
    st.sampled_from([IPD, PD]),
    st.booleans(),  # ack/nak asked for
)


def encode(ocu: str, which: int, to: jc.Address, ack: bool) -> tuple[bytes, tuple[str, int]]:
    source, addr = OCUS[ocu]
    return jc.encode(MESSAGES[which](), destination=to, source=source, ack_nak=1 if ack else 0), addr


def events(result: Any, kind: str) -> list[tuple[str, str]]:
    return [(e["message"], e["source"]) for e in result.record["events"] if e["event"] == kind]


def unauthorised(result: Any) -> list[tuple[str, str]]:
    return [
        (e["message"], e["source"])
        for e in result.record["events"]
        if e["event"] == "refused" and any(why in e["reason"] for why in UNAUTHORISED)
    ]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.lists(datagrams, max_size=8), min_size=1, max_size=6))
def test_the_screen_refuses_exactly_what_the_tick_would(batches):
    robot = SimulatedRobot(StairParams(7, 11, 12, 0.0), "ascend", ANDROS, seed=0)
    everything, screened = Controller(allow=ALLOW), Controller(allow=ALLOW)
    clock = [0.0]
    queue = DatagramQueue(lambda: clock[0], screen=screened.screen)
    for k, batch in enumerate(batches):
        t = clock[0] = k * 0.05
        frame = robot.read(t)
        sent = [encode(*d) for d in batch]
        naks = [reply for data, addr in sent for reply in queue.put(data, addr)]
        before = dict(queue.junk)
        full = everything.step(t, frame, [_inbound(t, data, addr) for data, addr in sent])
        rest = screened.step(t, frame, queue.drain())
        # The tick decides the same: what it accepts, who holds control, the lifecycle.
        assert events(rest, "accepted") == events(full, "accepted")
        assert [e for e in rest.record["events"] if e["event"] == "control"] == [
            e for e in full.record["events"] if e["event"] == "control"
        ]
        assert rest.record["controllers"] == full.record["controllers"]
        assert rest.record["state"] == full.record["state"]
        # What the screen refused, with what the tick still refused as unauthorised, is what the
        # tick refuses as unauthorised when it sees everything; each NAK asked for is sent.
        screened_now = sum(before.get(w, 0) for w in ("not_allowed", "not_in_control"))
        assert screened_now + len(unauthorised(rest)) == len(unauthorised(full))
        for reply in naks:
            header, _ = jc.decode(reply.data)
            assert header.ack_nak == NAK
        queue.junk.clear()


def _inbound(t: float, data: bytes, addr: tuple[str, int]) -> Inbound:
    return Inbound(t, data, f"{addr[0]}:{addr[1]}", "opc")


def test_a_command_after_a_control_request_in_the_same_batch_is_left_to_the_tick():
    """B takes control and commands in one batch: the screen, which decides on the control before
    the batch, must not refuse B's Standby."""
    robot = SimulatedRobot(StairParams(7, 11, 12, 0.0), "ascend", ANDROS, seed=0)
    c = Controller(allow=ALLOW)
    queue = DatagramQueue(lambda: 0.0, screen=c.screen)
    c.step(0.0, robot.read(0.0), [])  # Ready
    assert queue.put(*encode("b", MESSAGES.index(jc.Standby), IPD, True))  # not in control: NAKed now
    assert queue.junk == {"not_in_control": 1}
    queue.put(*encode("b", 1, IPD, True))  # Request Component Control, authority 6: would be granted
    assert queue.put(*encode("b", MESSAGES.index(jc.Standby), IPD, True)) == []
    result = c.step(0.05, robot.read(0.05), queue.drain())
    assert events(result, "accepted") == [("RequestComponentControl", "3.1.40.1"), ("Standby", "3.1.40.1")]
    assert c.state == "Standby" and queue.junk == {"not_in_control": 1}
    assert c.last_refusal is not None and c.last_refusal["reason"] == "not in control (take control first)"
    # Once that tick has applied it, control is decided before the tick again.
    queue.put(*encode("a", MESSAGES.index(jc.Resume), IPD, False))
    assert queue.junk == {"not_in_control": 2}
    queue.put(*encode("c", MESSAGES.index(jc.Resume), IPD, False))  # off the allow-list
    assert queue.junk == {"not_in_control": 2, "not_allowed": 1}
