"""A behaviour's flight model is built off the tick: ``Controller.preparation`` names the work,
``DatagramQueue`` holds the Set Behavior (and all behind it, in order) until it is done, and the
tick that starts the behaviour then finds the model cached."""

from __future__ import annotations

from dataclasses import replace

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.core.stair_estimator import flight_model
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.controller import Controller, Inbound
from ipd.service.server import DatagramQueue

OCU = jc.Address(2, 1, 40, 1)
IPD = jc.Address(1, 1, 99, 1)


def _bytes(message: jc.Message) -> bytes:
    return jc.encode(message, destination=IPD, source=OCU)


def _set_behavior(behavior: int = 1, rise: int = 7, run: int = 11, steps: int = 9) -> bytes:
    m = jc.SetBehavior(
        behavior=behavior, presence_vector=0b10111, parameter_1=rise, parameter_2=run, parameter_3=steps,
        parameter_5=0.0,
    )  # fmt: skip
    return _bytes(m)


class ManualDefer:
    """``defer`` that runs nothing until the test says so (as a thread that has not finished yet)."""

    def __init__(self) -> None:
        self.pending: list[tuple] = []

    def __call__(self, work, done) -> None:
        self.pending.append((work, done))

    def finish(self) -> None:
        work, done = self.pending.pop(0)
        work()
        done(None)


def test_a_set_behavior_and_everything_after_it_wait_for_its_preparation_in_order():
    controller, defer = Controller(), ManualDefer()
    queue = DatagramQueue(lambda: 1.0, prepare=controller.preparation, defer=defer)
    query = _bytes(jc.QueryComponentStatus())
    queue.put(query, ("127.0.0.1", 9))
    queue.put(_set_behavior(steps=7), ("127.0.0.1", 9))
    queue.put(query, ("127.0.0.1", 9))
    queue.put(_set_behavior(steps=8), ("127.0.0.1", 9))  # a second flight: prepared after the first
    assert [i.data for i in queue.drain()] == [query]  # only what came before the Set Behavior
    assert len(defer.pending) == 1 and queue.preparing
    defer.finish()
    assert [i.data for i in queue.drain()] == [_set_behavior(steps=7), query]
    assert len(defer.pending) == 1  # the second Set Behavior's own preparation, holding it
    defer.finish()
    assert [i.data for i in queue.drain()] == [_set_behavior(steps=8)] and not queue.preparing
    assert queue.prepared == 2


def test_a_failed_preparation_still_delivers_the_datagram():
    controller = Controller()

    def failing(work, done):
        done(OSError("no memory"))

    queue = DatagramQueue(lambda: 1.0, prepare=controller.preparation, defer=failing)
    queue.put(_set_behavior(), ("127.0.0.1", 9))
    assert [i.data for i in queue.drain()] == [_set_behavior()]


def test_only_a_stair_behaviour_with_the_estimator_needs_preparing():
    controller = Controller()
    assert controller.preparation(_bytes(jc.QueryComponentStatus())) is None
    assert controller.preparation(b"\x00garbage") is None
    assert controller.preparation(_set_behavior(behavior=7)) is None  # not a behaviour defined here
    assert controller.preparation(_set_behavior(rise=99)) is None  # refused by the tick anyway
    assert controller.preparation(_set_behavior()) is not None
    rules = Controller(replace(ANDROS, counter="rules"))
    assert rules.preparation(_set_behavior()) is None


def test_the_tick_that_starts_the_behaviour_finds_the_model_built():
    flight_model.cache_clear()
    controller = Controller()
    work = controller.preparation(_set_behavior(rise=8, run=10, steps=5))
    work()
    assert flight_model.cache_info().misses == 1
    robot = SimulatedRobot(StairParams(8, 10, 5, 0.0), "ascend", ANDROS, seed=1)
    inbox = [
        Inbound(0.0, _bytes(jc.RequestComponentControl(authority_code=6)), "127.0.0.1:9"),
        Inbound(0.0, _set_behavior(rise=8, run=10, steps=5), "127.0.0.1:9"),
    ]
    for k in range(5):
        controller.step(k * 0.05, robot.read(k * 0.05), inbox if k == 1 else [])
    assert controller.running is not None and controller.perception.counter_used == "estimator"
    info = flight_model.cache_info()
    assert info.misses == 1 and info.hits >= 1  # the start reused the prepared model
