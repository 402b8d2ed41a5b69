"""The public closed loop (``ipd.service.closed_loop.run_closed_loop``, docs/closed_loop.md): any
``Hardware`` through the whole controller in one call, the behaviour started by a Set Behavior
datagram, the summary from the controller's outputs and the world's truth, the trace replayable."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

import jaus_codec as jc
from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.core.stair_geometry import StairParams
from ipd.hardware.base import Hardware
from ipd.observe.replay import load_trace, replay_trace
from ipd.service.closed_loop import ClosedLoopError, run_closed_loop
from ipd.service.simulate import run_behavior, sim_world
from ipd.service.trace import read_trace


class BlocksRig:
    """A user's own bench: the robot on blocks, level and still, heading fixed, IR beams on the floor
    20 in away; only the flippers move, at the commanded rate (30 deg/s at 100 %)."""

    def __init__(self, heading_deg: float = 90.0) -> None:
        self.heading_deg = heading_deg
        self.front_deg = self.rear_deg = 0.0
        self.command = STOP
        self.t = 0.0
        self.written: list[tuple[float, ActuatorCommand]] = []

    def read(self, t: float) -> SensorFrame:
        dt, self.t = t - self.t, t
        self.front_deg += self.command.front_track_pct / 100.0 * 30.0 * dt
        self.rear_deg += self.command.rear_track_pct / 100.0 * 30.0 * dt
        return SensorFrame(
            t=t, ir_front_adc=80, ir_rear_adc=80, ir_front_in=20.0, ir_rear_in=20.0,
            track_front_deg=self.front_deg, track_rear_deg=self.rear_deg,
            heading_deg=self.heading_deg, pitch_deg=0.0, roll_deg=0.0,
            ir_age_s=0.0, dwt_age_s=0.0, compass_age_s=0.0,
        )  # fmt: skip

    def write(self, command: ActuatorCommand, t: float) -> None:
        self.command = command
        self.written.append((t, command))

    def close(self) -> None:
        pass


@dataclass
class RigTruth:
    """What the bench knows for sure: nothing climbed, the heading it was set to."""

    rig: BlocksRig
    nosings_passed: int = 0
    skew_deg: float = 0.0
    hazards: tuple = ()
    on_landing: bool = False
    on_floor: bool = True
    left_stairs: bool = False
    pitch_deg: float = 0.0

    @property
    def front_flipper_deg(self) -> float:
        return self.rig.front_deg

    @property
    def rear_flipper_deg(self) -> float:
        return self.rig.rear_deg


STAIRS = StairParams(7.0, 11.0, 3, 90.0)


def test_a_users_own_hardware_runs_through_the_whole_controller(tmp_path):
    rig = BlocksRig()
    assert isinstance(rig, Hardware)
    path = tmp_path / "rig.jsonl"
    summary, trace = run_closed_loop(rig, STAIRS, "ascend", max_time_s=30.0, trace=path)
    assert trace == str(path)
    # The opening sequence ran on the rig: front flippers raised towards the stair pitch, then the
    # protocol drove forward. On blocks the beams see the floor 20 in down, not a flight rising
    # ahead: the wrong-place check fails the climb before it starts (issue 12), long before 30 s.
    assert summary["stage"] >= 2 and summary["protocol"] == 1
    assert 0.8 * STAIRS.pitch_deg < rig.front_deg < 1.1 * STAIRS.pitch_deg
    assert max(c.linear_x_pct for _, c in rig.written) > 0.0
    assert summary["result"] == "FAILURE" and summary["reason"].startswith("wrong place")
    assert rig.written[-1][1].is_stop and summary["sim_time_s"] < 30.0
    assert summary["ticks"] == len(rig.written)
    assert summary["steps_true"] is None and summary["hazards"] is None  # no truth callback given
    lines = list(read_trace(path))
    inbound = [bytes.fromhex(i["hex"]) for line in lines for i in line.get("inbound", ())]
    messages = [type(jc.decode(data)[1]).__name__ for data in inbound]
    assert messages == ["RequestComponentControl", "SetBehavior"]
    assert lines[-1] == {
        "version": 2, "kind": "end", "t": lines[-2]["t"], "reason": "complete", "ticks": summary["ticks"]
    }  # fmt: skip
    assert replay_trace(load_trace(path)).identical


def test_at_the_time_limit_the_operator_stops_the_robot(tmp_path):
    rig = BlocksRig()
    path = tmp_path / "rig.jsonl"
    summary, _ = run_closed_loop(rig, STAIRS, "ascend", max_time_s=2.0, trace=path)
    assert summary["result"] == "FAILURE" and summary["reason"] == "timeout"
    # At the limit the operator's Set Emergency stops the robot, then the loop settles for 1 s.
    assert all(c.is_stop for t, c in rig.written if t >= 2.0)
    assert summary["ticks"] == len(rig.written) == round(3.0 / 0.05)
    lines = list(read_trace(path))
    inbound = [bytes.fromhex(i["hex"]) for line in lines for i in line.get("inbound", ())]
    messages = [type(jc.decode(data)[1]).__name__ for data in inbound]
    assert messages == ["RequestComponentControl", "SetBehavior", "SetEmergency"]
    assert lines[-1]["reason"] == "timeout" and lines[-1]["ticks"] == 60
    assert replay_trace(load_trace(path)).identical


def test_the_truth_callback_fills_the_world_part_of_the_summary():
    rig = BlocksRig()
    truth = RigTruth(rig)
    summary, trace = run_closed_loop(rig, STAIRS, "ascend", max_time_s=10.0, truth=lambda: truth, seed=5)
    assert trace is None and summary["seed"] == 5
    assert summary["steps_true"] == 0 and summary["hazards"] == [] and summary["on_floor"]
    assert summary["front_flipper_deg"] == round(rig.front_deg, 3) > 10.0


def test_the_behaviour_waits_for_start_after_s():
    rig = BlocksRig()
    seen: list[tuple[float, list[str]]] = []

    def watch(tick):
        seen.append((tick.t, [e["event"] for e in tick.result.record["events"]]))

    run_closed_loop(rig, STAIRS, "ascend", start_after_s=2.0, max_time_s=3.0, settle_s=0.0, on_tick=watch)
    (started,) = [t for t, events in seen if "start" in events]
    assert started == min(t for t, _ in seen if t >= 2.0)


def test_stairs_set_behavior_cannot_carry_are_refused_before_the_run():
    rig = BlocksRig()
    with pytest.raises(ClosedLoopError, match="out of range"):  # 0.4 in rounds to 0 in
        run_closed_loop(rig, StairParams(0.4, 11.0, 3, 90.0), "ascend")
    assert rig.written == []


class ForwardingBench:
    """Hardware in the loop: a bench that forwards to a simulated world (here the project's own)."""

    def __init__(self, world: Hardware) -> None:
        self.world = world
        self.reads = 0

    def read(self, t: float) -> SensorFrame:
        self.reads += 1
        return self.world.read(t)

    def write(self, command: ActuatorCommand, t: float) -> None:
        self.world.write(command, t)

    def close(self) -> None:
        self.world.close()


def test_ipd_sim_is_this_one_call():
    params = StairParams(7.3, 10.6, 2, 30.0)  # fractional: commanded as 7 in and 11 in
    world = sim_world("ascend", params, seed=3)
    bench = ForwardingBench(world)
    summary, _ = run_closed_loop(bench, params, "ascend", seed=3, truth=lambda: world.truth)
    assert {**summary, "world": "kinematic"} == run_behavior("ascend", params, seed=3)
    assert summary["result"] == "SUCCESS" and summary["steps_counted"] == summary["steps_true"] == 2
    assert bench.reads == summary["ticks"]
