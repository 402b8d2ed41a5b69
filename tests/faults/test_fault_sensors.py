"""Bad sensor data mid-climb (issue 8): compass sentences with bad checksums, truncated lines and
baud garbage; IR dropouts and spikes; a DWT stuck at a rail.

One-off bad samples are counted, recorded and dropped, and the climb goes on to the exact step
count; a sensor that delivers nothing usable goes stale and the robot stops within one tick of
its timeout; a DWT reading outside its calibrated span is a fault the tick it is read.
"""

from __future__ import annotations

import random
from dataclasses import replace

import pytest
from fault_rig import STAIRS, ClimbRig, SerialWorld, failure_events, is_stop

from ipd.core.frames import SensorFrame
from ipd.core.perception import DWT_RAIL_MARGIN_V, Perception
from ipd.core.profile import ANDROS
from ipd.hardware.sim import SensorDropout, SimNoise, SimulatedRobot


def _serial_rig(tmp_path, seed: int = 0) -> tuple[ClimbRig, SerialWorld]:
    robot = SimulatedRobot(STAIRS, "ascend", ANDROS, seed=seed)
    world = SerialWorld(tmp_path, robot)
    return ClimbRig(tmp_path, world, robot), world


def _corrupt_compass(seed: int):
    """Every 5th sentence a flipped bit, every 7th cut short, every 11th behind a burst of baud garbage."""
    rng = random.Random(seed)

    def corrupt(k: int, sentence: bytes) -> bytes:
        if k % 5 == 0:
            bad = bytearray(sentence)
            bad[3] ^= 0x04
            return bytes(bad)
        if k % 7 == 0:
            return sentence[: len(sentence) // 2]
        if k % 11 == 0:
            return bytes(rng.randrange(256) for _ in range(12)) + sentence
        return sentence

    return corrupt


def test_bad_compass_sentences_are_dropped_and_the_climb_is_exact(tmp_path):
    rig, world = _serial_rig(tmp_path)
    world.compass_filter = _corrupt_compass(3)
    rig.start_climb()
    rig.until_idle()
    assert rig.climbed_correctly()
    counts = world.hw.compass.decoder.counts
    assert counts["checksum"] > 50 and counts["garbage"] > 50 and counts["ok"] > 500
    ticks, _ = rig.close()
    assert not failure_events(ticks)
    recorded = {f for line in ticks for f in line["frame"]["faults"]}
    assert {"compass:checksum", "compass:garbage"} <= recorded  # the trace says what was dropped


def test_compass_at_the_wrong_baud_rate_fails_after_its_timeout(tmp_path):
    rig, world = _serial_rig(tmp_path)
    rig.start_climb()
    rig.ticks(300)
    rng = random.Random(9)
    world.compass_filter = lambda k, s: bytes(rng.randrange(256) for _ in range(len(s)))
    garbled_at = rig.k
    rig.ticks(20)
    failed = rig.first(lambda r: r.record["state"] == "Failure", garbled_at)
    assert failed is not None and all(is_stop(r) for r in rig.results[failed:])
    assert rig.frames[failed].compass_age_s > ANDROS.compass_timeout_s >= rig.frames[failed - 1].compass_age_s
    ticks, _ = rig.close()
    assert failure_events(ticks)[0]["devices"] == ["compass"]


@pytest.mark.parametrize("rail", [0, 255])
def test_dwt_stuck_at_a_rail_is_a_fault_the_tick_it_is_read(tmp_path, rail):
    rig, world = _serial_rig(tmp_path)
    rig.start_climb()
    rig.ticks(200)
    stuck_at = rig.k
    world.board_filter = lambda k, v: (v[0], v[1], rail, v[3])  # the front draw wire snapped / shorted
    rig.ticks(10)
    failed = rig.first(lambda r: r.record["state"] == "Failure", stuck_at)
    assert failed is not None and failed <= stuck_at + 1  # the first frame that carries it
    assert all(is_stop(r) for r in rig.results[failed:])
    ticks, _ = rig.close()
    assert failure_events(ticks)[0]["devices"] == ["dwt_front:rail"]


def test_dwt_at_its_end_stops_is_not_a_rail():
    """The calibrated stops themselves (flipper at -65 / +85 deg) and wiper noise are not faults."""
    cal = ANDROS.dwt_front
    for volts in (
        cal.v_low,
        cal.v_high,
        cal.v_low - DWT_RAIL_MARGIN_V / 2,
        cal.v_high + DWT_RAIL_MARGIN_V / 2,
    ):
        frame = SensorFrame(
            0.0, dwt_front_v=volts, dwt_rear_v=volts, dwt_age_s=0.0, ir_age_s=0.0, compass_age_s=0.0
        )
        assert not [s for s in Perception(ANDROS).update(frame).stale if "rail" in s]


def _sim_rig(tmp_path, **robot_kw) -> ClimbRig:
    robot = SimulatedRobot(STAIRS, "ascend", ANDROS, seed=robot_kw.pop("seed", 0), **robot_kw)
    return ClimbRig(tmp_path, robot, robot)


def test_short_ir_dropouts_and_spikes_do_not_spoil_the_count(tmp_path):
    dropouts = [SensorDropout("ir", at, 0.15) for at in (12.0, 19.5, 27.0, 34.5)]  # 3 ticks each
    rig = _sim_rig(tmp_path, seed=4, disturbances=dropouts, noise=replace(SimNoise(), ir_spike_prob=0.02))
    rig.start_climb()
    rig.until_idle()
    assert rig.climbed_correctly()
    ticks, _ = rig.close()
    assert not failure_events(ticks)
    assert max(line["frame"]["ir_age_s"] for line in ticks) >= 0.1  # the dropouts did happen


def test_ir_dropout_longer_than_its_timeout_stops_the_climb(tmp_path):
    rig = _sim_rig(tmp_path, disturbances=[SensorDropout("ir", 15.0, 1.0)])
    rig.start_climb()
    rig.until_idle()
    failed = rig.first(lambda r: r.record["state"] == "Failure")
    assert failed is not None
    assert rig.frames[failed].ir_age_s > ANDROS.ir_timeout_s >= rig.frames[failed - 1].ir_age_s
    assert all(is_stop(r) for r in rig.results[failed:])
    ticks, _ = rig.close()
    assert failure_events(ticks)[0]["devices"] == ["ir"]
