"""The JAUS side under fault (issue 8): duplicated, reordered and lost datagrams, a flood, a
lower-authority OCU trying to take control mid-climb, and a short hypothesis fuzz of the
datagram handler (the million-input run is ``tools/fuzz_datagrams.py``, by hand).

In-process: the whole controller in the real ``TickLoop.tick`` on the simulated robot, with
the service's trace and log. Every test ends with the climb's outcome against ground truth and
the check that no trace or log line was lost.
"""

from __future__ import annotations

import random

from fault_rig import IPD, OCU_LOW, PEER_LOW, STAIRS, ClimbRig, Ocu, replies, set_behavior
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.hardware.sim import SimulatedRobot
from ipd.service.controller import Controller, Inbound


def _rig(tmp_path, seed: int = 0) -> ClimbRig:
    robot = SimulatedRobot(STAIRS, "ascend", ANDROS, seed=seed)
    return ClimbRig(tmp_path, robot, robot)


def _acked(result, peer: str) -> dict[str, int]:
    return {type(m).__name__: h.ack_nak for h, m in replies(result, peer) if h.ack_nak in (2, 3)}


def test_duplicated_datagrams_do_not_restart_the_climb(tmp_path):
    rig = _rig(tmp_path)
    rig.ticks(2)
    control = rig.ocu.datagram(jc.RequestComponentControl(authority_code=6), ack=0)
    rig.tick(control, control)
    behave = rig.ocu.datagram(set_behavior(1))
    rig.tick(behave, behave)  # duplicated on the wire
    rig.ticks(300)
    steps_before = rig.results[-1].record["percepts"]["step_count"]
    assert steps_before >= 1
    again = rig.tick(behave)  # a late duplicate, mid-climb
    assert _acked(again, rig.ocu.peer) == {"SetBehavior": 3}
    assert again.record["percepts"]["step_count"] == steps_before  # the count was not zeroed
    rig.until_idle()
    assert rig.climbed_correctly()
    ticks, _ = rig.close()
    assert sum(e["event"] == "start" for line in ticks for e in line["events"]) == 1
    assert sum(e["event"] == "duplicate" for line in ticks for e in line["events"]) == 2


def test_reordered_datagrams_are_refused_then_the_retry_climbs(tmp_path):
    rig = _rig(tmp_path)
    rig.ticks(2)
    control = rig.ocu.datagram(jc.RequestComponentControl(authority_code=6), ack=0)
    behave = rig.ocu.datagram(set_behavior(1))
    r = rig.tick(behave, control)  # arrived in the wrong order
    assert _acked(r, rig.ocu.peer) == {"SetBehavior": 2} and rig.state == "Ready_Idle"
    r = rig.tick(rig.ocu.datagram(set_behavior(1)))  # the OCU's retry on the NAK
    assert _acked(r, rig.ocu.peer) == {"SetBehavior": 3}
    rig.until_idle()
    assert rig.climbed_correctly()
    rig.close()


def test_lost_datagrams_with_retries_still_climb(tmp_path):
    """30 % of datagrams lost both ways; the OCU resends until it sees its ACK, and polls status."""
    rig = _rig(tmp_path)
    rng = random.Random(30)
    lossy = lambda items: [i for i in items if rng.random() >= 0.3]  # noqa: E731
    rig.ticks(2)
    for message, ack in ((jc.RequestComponentControl(authority_code=6), 0), (set_behavior(1), 1)):
        for _ in range(50):
            r = rig.tick(*lossy([rig.ocu.datagram(message, ack=ack)]))
            got = [type(m).__name__ for h, m in lossy(replies(r))]
            if "ConfirmComponentControl" in got or (ack and "SetBehavior" in got):
                break
    assert rig.state == "Ready_Executing_Behavior1"
    rig.until_idle(make_inbox=lambda k: lossy([rig.ocu.datagram(jc.QueryComponentStatus(), ack=0)]))
    assert rig.climbed_correctly()
    rig.close()


def _flood_batch(rng: random.Random, intruder: Ocu, n: int) -> list[Inbound]:
    """A tick's share of 5,000 datagrams a second: valid queries, malformed, unauthorized commands."""
    out = []
    for i in range(n):
        kind = i % 3
        if kind == 0:
            out.append(intruder.datagram(jc.QueryComponentStatus(), ack=0))
        elif kind == 1:
            out.append(Inbound(0.0, bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))), PEER_LOW))
        else:
            out.append(intruder.datagram(rng.choice([jc.Standby(), jc.Shutdown(), set_behavior(2)])))
    return out


def test_a_flood_of_mixed_datagrams_does_not_stop_the_climb(tmp_path):
    rig = _rig(tmp_path)
    rng, intruder = random.Random(5), Ocu(OCU_LOW, PEER_LOW)
    rig.start_climb()
    per_tick = int(5000 * ANDROS.tick_s)
    flood_ticks = 100
    rig.ticks(flood_ticks, lambda k: _flood_batch(rng, intruder, per_tick))
    counters = rig.controller.counters
    unauthorized = malformed = flood_ticks * sum(i % 3 == 2 for i in range(per_tick))
    assert counters["refused"] >= unauthorized
    assert counters["malformed"] >= malformed * 0.9  # a few random byte strings decode as something
    assert rig.state == "Ready_Executing_Behavior1"
    rig.until_idle()
    assert rig.climbed_correctly()
    ticks, logs = rig.close()
    assert sum(len(line["inbound"]) for line in ticks) >= flood_ticks * per_tick  # every datagram recorded
    assert (
        sum(line["event"] == "dropped" for line in logs)
        == counters["malformed"] + counters["unknown"] + counters["unroutable"]
    )


def test_a_lower_authority_ocu_cannot_take_control_mid_climb(tmp_path):
    rig = _rig(tmp_path)
    rig.start_climb()
    rig.ticks(200)
    low = Ocu(OCU_LOW, PEER_LOW)
    r = rig.tick(low.datagram(jc.RequestComponentControl(authority_code=2), ack=0))
    assert [type(m).__name__ for _, m in replies(r, PEER_LOW)] == ["RejectComponentControl"]
    r = rig.tick(low.datagram(jc.Standby()), low.datagram(set_behavior(2)))
    assert _acked(r, PEER_LOW) == {"Standby": 2, "SetBehavior": 2}
    assert rig.state == "Ready_Executing_Behavior1"
    assert rig.results[-1].record["controllers"][str(IPD.component)] == str(rig.ocu.address)
    rig.until_idle()
    assert rig.climbed_correctly()
    _, logs = rig.close()
    refusals = {
        line["message"]: line["reason"]
        for line in logs
        if line["event"] == "refused" and line["source"] == str(OCU_LOW)
    }
    assert set(refusals) == {"RequestComponentControl", "Standby", "SetBehavior"}
    assert "not in control" in refusals["Standby"] and "not in control" in refusals["SetBehavior"]


_CONTROLLER = Controller(ANDROS)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.binary(max_size=64), max_size=8), st.sampled_from(["opc", "raw"]))
def test_fuzzed_datagrams_never_crash_the_step(datagrams, framing):
    """Random bytes, and real messages with bytes flipped, through ``Controller.step``."""
    from ipd.core.frames import SensorFrame

    seeds = [jc.encode(set_behavior(1), destination=IPD, source=OCU_LOW), *datagrams]
    mutated = [bytes(b ^ 0x5A if i % 7 == 3 else b for i, b in enumerate(seeds[0]))]
    inbox = [Inbound(0.0, d, PEER_LOW, framing) for d in (*datagrams, *mutated)]
    result = _CONTROLLER.step(0.0, SensorFrame(0.0), inbox)
    assert result.command.is_stop  # no sensors: nothing may move
