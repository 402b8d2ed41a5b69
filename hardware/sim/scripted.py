"""A scripted driver for the simulated world: the test, benchmark and plot harness, not a controller.

It cheats on purpose: it reads the ground truth to decide *when* to move the flippers, so tests of
the world (hazard rules, the stair counter on a simulated trace, the benchmark) do not depend on the
behaviour trees of another issue. Flipper angles are servoed on the DWT readings, like the real thing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ipd.core.frames import STOP, ActuatorCommand, SensorFrame
from ipd.hardware.sim.world import GroundTruth, SimulatedRobot


def servo_pct(target_deg: float, angle_deg: float | None, gain: float = 6.0, deadband: float = 1.0) -> float:
    """Flipper rate command towards a target: proportional, so the 0.2 s lag overshoots little."""
    if angle_deg is None:
        return 0.0
    err = target_deg - angle_deg
    if abs(err) <= deadband:
        return 0.0
    return max(-100.0, min(100.0, gain * err))


@dataclass
class ScriptedClimber:
    """Ascent or descent by rules on the ground truth, roughly the thesis's protocol 2.

    Ascent: front flippers to ``raise_deg`` (default beta) before the first riser, rear level; drive at
    ``speed_pct``; after 2 nosings the front flippers go parallel to the stair line (0); from nosing
    ``catch_at`` (default steps - 1) they go down to ``catch_deg`` to catch the nose at the apex, and
    back to 0 once both axles are on the landing.
    Descent: level, drive until the front axle is ``edge_in`` from the landing edge, stop, front
    flippers down to ``catch_deg``, drive over the edge, front flippers back to 0 once on the flight.
    Stops once the run has ``left_stairs``, ``clear_in`` further on.
    """

    robot: SimulatedRobot
    speed_pct: float = 50.0
    raise_deg: float | None = None
    catch_deg: float = -60.0
    catch_at: int | None = None
    clear_in: float = 6.0
    edge_in: float = 1.0
    phase: str = "prepare"
    _left_at: float | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        p = self.robot.params
        if self.raise_deg is None:
            self.raise_deg = p.pitch_deg
        if self.catch_at is None:
            self.catch_at = max(1, p.steps - 1)

    def __call__(self, frame: SensorFrame, truth: GroundTruth) -> ActuatorCommand:
        front, rear = frame.track_front_deg, frame.track_rear_deg
        if self.robot.direction == "ascend":
            if self.phase == "prepare":
                target = self.raise_deg
                if front is not None and abs(front - target) <= 2.0:
                    self.phase = "climb"
                else:
                    return ActuatorCommand(0.0, 0.0, servo_pct(target, front), servo_pct(0.0, rear))
            if truth.on_landing and truth.pitch_deg < 0.5 * self.robot.params.pitch_deg:
                target = 0.0
            elif truth.nosings_passed >= self.catch_at:
                target = self.catch_deg
            elif truth.nosings_passed >= 2:
                target = 0.0
            else:
                target = self.raise_deg
        else:
            edge = self.robot.stair.landing_x_in
            if self.phase == "prepare":  # level, flippers in line, drive to the edge (thesis 3.2.7)
                if truth.front_axle_x_in > edge + self.edge_in:
                    return ActuatorCommand(self.speed_pct, 0.0, 0.0, servo_pct(0.0, rear))
                self.phase = "catch"
            if self.phase == "catch":  # stopped at the edge: front flippers down to catch
                if front is not None and abs(front - self.catch_deg) <= 2.0:
                    self.phase = "climb"
                else:
                    return ActuatorCommand(0.0, 0.0, servo_pct(self.catch_deg, front), servo_pct(0.0, rear))
            on_flight = truth.pitch_deg < -0.8 * self.robot.params.pitch_deg
            target = 0.0 if on_flight or truth.nosings_passed >= 3 else self.catch_deg
        if truth.left_stairs:
            if self._left_at is None:
                self._left_at = truth.distance_travelled_in
            if truth.distance_travelled_in - self._left_at >= self.clear_in:
                self.phase = "done"
                return STOP
        return ActuatorCommand(self.speed_pct, 0.0, servo_pct(target, front), servo_pct(0.0, rear))


Controller = Callable[[SensorFrame, GroundTruth], ActuatorCommand]


@dataclass(frozen=True, slots=True)
class Tick:
    """One recorded tick: what the sensors said, the truth at that moment, the command written."""

    frame: SensorFrame
    truth: GroundTruth
    command: ActuatorCommand


def run(
    robot: SimulatedRobot,
    controller: Controller,
    duration_s: float,
    until: Callable[[GroundTruth], bool] | None = None,
    record: bool = True,
) -> list[Tick]:
    """Tick the robot at the profile's rate (t = i / tick_hz) for ``duration_s`` or until ``until``."""
    hz = robot.profile.tick_hz
    ticks: list[Tick] = []
    n = round(duration_s * hz)
    for i in range(n + 1):
        t = i / hz
        frame = robot.read(t)
        truth = robot.truth
        cmd = controller(frame, truth)
        robot.write(cmd, t)
        if record:
            ticks.append(Tick(frame, truth, cmd))
        if until is not None and until(truth):
            break
    return ticks
