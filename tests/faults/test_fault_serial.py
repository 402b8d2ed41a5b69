"""A serial device that vanishes, answers garbage or stalls mid-climb (issue 8, fault injection).

The real drivers (``SerialHardware``) over real ptys, the simulated robot playing the devices, the
whole controller in virtual time. Each test asserts what the robot does (stopped within one tick
of the fault being visible, IPD in Failure, the trace naming why), that Reset recovers once the
device is back, and that no trace or log line was lost.
"""

from __future__ import annotations

import math
import random

import pytest
from fault_rig import STAIRS, ClimbRig, SerialWorld, failure_events, is_stop

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.hardware.sim import SimulatedRobot

MID_CLIMB_TICKS = 300  # 15 s into a 4-step ascent: on the flight


def _rig(tmp_path, seed: int = 0) -> tuple[ClimbRig, SerialWorld]:
    robot = SimulatedRobot(STAIRS, "ascend", ANDROS, seed=seed)
    world = SerialWorld(tmp_path, robot)
    return ClimbRig(tmp_path, world, robot), world


def _fault_tick(rig: ClimbRig, name: str, start: int) -> int | None:
    """The first tick from ``start`` whose percepts name the fault ``name``."""
    stale = [r.record["percepts"]["stale"] for r in rig.results]
    return next((i for i in range(start, len(stale)) if any(name in d for d in stale[i])), None)


def _odometer(rig: ClimbRig) -> float:
    return rig.robot.truth.distance_travelled_in


@pytest.mark.parametrize("device", ["compass", "board", "andros"])
def test_vanished_device_stops_the_robot_within_one_tick_and_reset_recovers(tmp_path, device):
    rig, world = _rig(tmp_path)
    rig.start_climb()
    rig.ticks(MID_CLIMB_TICKS)
    assert rig.state == "Ready_Executing_Behavior1" and _odometer(rig) > 0
    gone_at = rig.k
    getattr(world, device).vanish()
    rig.ticks(40)  # 2 s
    fault = {"compass": "compass:closed", "board": "sensor_board:closed", "andros": "andros:closed"}[device]
    seen = _fault_tick(rig, fault, gone_at)
    assert seen is not None and seen <= gone_at + 1  # read (or, for the link, written) on the next tick
    assert is_stop(rig.results[seen]) and rig.results[seen].record["state"] == "Failure"
    assert all(is_stop(r) for r in rig.results[seen:])
    if device != "andros":  # the link still carries STOP at its next 5 Hz slot: the robot is still
        still = _odometer(rig)
        rig.ticks(20)
        assert _odometer(rig) == still
    # The device comes back at the same path: the driver reopens it; Failure holds until Reset.
    getattr(world, device).come_back()
    rig.ticks(30)
    assert rig.state == "Failure" and not rig.frames[-1].faults
    rig.tick(rig.ocu.datagram(jc.Reset()))
    rig.ticks(3)
    assert rig.state == "Ready_Idle"
    ticks, logs = rig.close()
    (failure,) = failure_events(ticks)
    assert fault in failure["devices"]
    assert any(line["event"] == "failure" and fault in line["devices"] for line in logs)
    assert [line["state"] for line in logs if line["event"] == "state"][-2:] == ["Initialize", "Ready_Idle"]


def test_stalled_device_fails_one_tick_after_its_timeout_and_recovers(tmp_path):
    rig, world = _rig(tmp_path)
    rig.start_climb()
    rig.ticks(MID_CLIMB_TICKS)
    world.compass_filter = lambda k, sentence: b""  # the TCM2 stops talking; the port stays open
    stalled_at = rig.k
    rig.ticks(20)
    failed = rig.first(lambda r: r.record["state"] == "Failure", stalled_at)
    assert failed is not None
    assert rig.frames[failed].compass_age_s > ANDROS.compass_timeout_s
    assert rig.frames[failed - 1].compass_age_s <= ANDROS.compass_timeout_s
    assert failed - stalled_at <= math.ceil(ANDROS.compass_timeout_s / ANDROS.tick_s) + 1
    assert all(is_stop(r) for r in rig.results[failed:])
    world.compass_filter = None
    rig.tick(rig.ocu.datagram(jc.Reset()))
    rig.ticks(3)
    assert rig.state == "Ready_Idle"
    ticks, _ = rig.close()
    assert failure_events(ticks)[0]["devices"] == ["compass"]


def test_board_answering_garbage_fails_without_a_crash(tmp_path):
    rig, world = _rig(tmp_path)
    rig.start_climb()
    rig.ticks(MID_CLIMB_TICKS)
    rng = random.Random(8)
    world.board_filter = lambda k, values: bytes(rng.randrange(256) for _ in range(8))
    garbled_at = rig.k
    rig.ticks(20)
    failed = rig.first(lambda r: r.record["state"] == "Failure", garbled_at)
    assert failed is not None and all(is_stop(r) for r in rig.results[failed:])
    decoder = world.hw.board.decoder
    assert decoder.counts["garbage"] + decoder.counts["crc"] > 0
    ticks, _ = rig.close()
    why = failure_events(ticks)[0]["devices"]
    assert "ir" in why and "dwt" in why  # no frame decodes: both go stale
    recorded = {f for line in ticks[garbled_at:] for f in line["frame"]["faults"]}
    assert recorded & {"sensor_board:garbage", "sensor_board:crc"}
