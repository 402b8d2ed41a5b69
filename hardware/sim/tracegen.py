"""Stair IR trace generator (thesis appendix B, issue 3): what the two GP2D12s read as a robot rides
a staircase, with the true step events to score a counter against.

The chassis is a rigid plank of ``chassis_length_in`` resting on the stair profile: its contact line
is the edge of the upper convex hull of the profile (floor, nosings, landing) under its centre, taken
over the plank's span. On the flight that is the stair line through the nosings (the robot rides
on the nosings, appendix B's frame); at the foot and the top it gives the transitions (rear on the
floor and front on a nosing; the tip over the apex when the centre passes the landing edge). Each
sensor sits ``sensor_height_in`` above that line, 1 in apart (thesis 2.3.1), its beam
perpendicular to the chassis (appendix B: gamma = 90 deg), ranged with ``Staircase.raycast`` and
read through :class:`ipd.core.ir_model.GP2D12Model` (31.25 Hz refresh polled at 20 Hz, quantisation,
Gaussian noise, spikes).

A beam crossing a nosing it sees is a true crossing; the true step events follow from the
crossings by the rule the thesis states (front first +1, rear first -1; a sensor going back over
the nosing it alone crossed takes the step off), so a trace's ``count`` is what a perfect counter
reports. Pure and seeded.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ipd.core.ir_model import GP2D12Model, IRNoise
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.core.stair_geometry import Staircase
from ipd.core.stair_surface import (
    ChassisPose,
    Mode,
    StairSurface,
    SurfaceSpec,
    beam_ray,
    chassis_line,
)

MAX_RANGE_IN = 40.0


@dataclass(frozen=True, slots=True)
class TraceSpec:
    """One run: the staircase, the sensor height, the motion programme, the noise, the seed."""

    rise_in: float = 7.0
    run_in: float = 11.0
    steps: int = 6
    sensor_height_in: float = 4.0
    speed_in_s: float = 5.0
    speed_variation: float = 0.3  # +- fraction, slowly varying
    mode: Mode = "ascend"
    stops: int = 0  # random stops of 0.5-2 s
    stop_between: bool = False  # stop once with a nosing between the two sensors
    reverse_between: bool = False  # ... and back off over it before going on
    slips: tuple[int, ...] = ()  # slide back k steps, one entry per slip
    noise_sd_counts: float = 0.7
    spike_prob: float = 0.0
    seed: int = 0
    # Issue 12's disturbances of a real building (``ipd.core.stair_surface``); all off by default.
    texture_rms_in: float = 0.0  # carpet-like texture on treads, floor and landing
    overhang_in: float = 0.0  # square-edged nosing projection past the riser face
    nosing_radius_in: float = 0.0  # rounding of the nosing's top front corner
    noise_far_counts: float | None = None  # GP2D12 noise at the far end of its range (None: flat)

    def surface(self) -> SurfaceSpec:
        """The surface this run's flight has; its texture is seeded from ``seed`` (fixed to it)."""
        return SurfaceSpec(self.texture_rms_in, self.seed ^ 0x5EED, self.overhang_in, self.nosing_radius_in)


@dataclass(frozen=True, slots=True)
class TrueEvent:
    t: float
    delta: int
    count: int


@dataclass
class Trace:
    spec: TraceSpec
    t: np.ndarray
    front_adc: np.ndarray
    rear_adc: np.ndarray
    front_in: np.ndarray  # true beam distances
    rear_in: np.ndarray
    pitch_deg: np.ndarray
    events: list[TrueEvent] = field(default_factory=list)
    end_of_world_t: float | None = None  # descent: the front beam passing the landing edge

    @property
    def count(self) -> int:
        return self.events[-1].count if self.events else 0

    def rows(self) -> list[dict[str, float | int]]:
        return [
            {"t": round(float(t), 4), "front_adc": int(f), "rear_adc": int(r)}
            for t, f, r in zip(self.t, self.front_adc, self.rear_adc, strict=True)
        ]

    def write_csv(self, path: str | Path) -> None:
        """The ``ipd stairs`` format: header ``t,front_adc,rear_adc,front_in,rear_in,pitch_deg``."""
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", "front_adc", "rear_adc", "front_in", "rear_in", "pitch_deg"])
            for i in range(len(self.t)):
                w.writerow(
                    [
                        f"{self.t[i]:.3f}",
                        int(self.front_adc[i]),
                        int(self.rear_adc[i]),
                        f"{self.front_in[i]:.3f}",
                        f"{self.rear_in[i]:.3f}",
                        f"{self.pitch_deg[i]:.2f}",
                    ]
                )


class _Sensor:
    """Pose of one sensor on the chassis: ``offset`` along the chassis from its centre."""

    def __init__(self, offset: float, height: float) -> None:
        self.offset, self.height = offset, height

    def ray(self, xc: float, zc: float, th: float) -> tuple[float, float, float, float]:
        return beam_ray(xc, zc, th, self.offset, self.height)


def _speed_factor(rng: np.random.Generator, var: float):
    f1, f2 = rng.uniform(0.05, 0.3, 2)
    p1, p2 = rng.uniform(0, 2 * math.pi, 2)

    def factor(t: float) -> float:
        return 1.0 + var * (
            0.6 * math.sin(2 * math.pi * f1 * t + p1) + 0.4 * math.sin(2 * math.pi * f2 * t + p2)
        )

    return factor


def generate(spec: TraceSpec, profile: PlatformProfile = ANDROS) -> Trace:
    """Simulate one run at the profile's tick rate; see the module docstring."""
    rng = np.random.default_rng(spec.seed)
    surface = StairSurface(Staircase(spec.rise_in, spec.run_in, spec.steps, 0.0), spec.surface())
    stairs = surface.body_stairs()  # what the chassis rests on: the nosing edges
    d = -1.0 if spec.mode == "descend" else 1.0
    xc, x_goal = _start_and_goal(spec, stairs, profile, rng)
    noise = IRNoise(spec.noise_sd_counts, spec.spike_prob, 0.1, spec.noise_far_counts)
    beams = [
        _Beam(
            _Sensor(d * offset, spec.sensor_height_in),
            GP2D12Model(profile.gp2d12, noise, np.random.default_rng(rng.integers(1 << 32))),
            surface,
        )
        for offset in (profile.ir_front_x_in, profile.ir_rear_x_in)
    ]
    motion = _Motion(spec, profile, rng, xc, x_goal)
    dt = profile.tick_s
    t = 0.0
    ts: list[float] = []
    pitch: list[float] = []
    crossings: list[tuple[float, int, int]] = []  # (t, sensor 0/1, nosing)
    eow_t: float | None = None
    pose = ChassisPose(stairs, spec.mode, profile)
    th: float | None = None
    tail = int(1.0 / dt)  # a second at rest at the end, so late detections are inside the trace
    while tail > 0 and t < 600.0:
        if motion.arrived():
            motion.stop_for_good()
            tail -= 1
        zc, th = pose.at(motion.xc, th)
        ts.append(t)
        pitch.append(math.degrees(th))
        for i, beam in enumerate(beams):
            for tc, k in beam.sense(t, dt, motion.xc, zc, th):
                crossings.append((tc, i, k))
                if i == 0:
                    motion.front_nosings_crossed += 1
                    if spec.mode == "descend" and k == spec.steps and eow_t is None:
                        eow_t = tc
        motion.advance(t, dt, th, crossings)
        t += dt
    front, rear = beams
    return Trace(
        spec,
        np.asarray(ts),
        np.asarray(front.adc, dtype=np.int64),
        np.asarray(rear.adc, dtype=np.int64),
        np.asarray(front.distance),
        np.asarray(rear.distance),
        np.asarray(pitch),
        true_events(crossings),
        eow_t,
    )


def _start_and_goal(
    spec: TraceSpec, stairs: Staircase, profile: PlatformProfile, rng: np.random.Generator
) -> tuple[float, float]:
    """Where the chassis centre starts and where the run ends, per mode."""
    half = profile.chassis_length_in / 2
    x_top = stairs.landing_x_in
    if spec.mode == "ascend":
        # Level on the floor, the raised flippers a few inches short of meeting nosing 1.
        return -half - spec.run_in - 4.0 - float(rng.uniform(0, 10)), x_top + half + 8.0
    if spec.mode == "descend":
        return x_top + half + 6.0 + float(rng.uniform(0, 10)), -half - 8.0
    # On the flight all the way: both plank ends on nosings.
    xc = half + spec.run_in + float(rng.uniform(0, spec.run_in))
    # Start with the front beam in a pocket, so the first nosing is approached from afar.
    beta = math.atan2(spec.rise_in, spec.run_in)
    xf = xc + profile.ir_front_x_in * math.cos(beta)
    xc += (0.6 * spec.run_in - xf % spec.run_in) % spec.run_in
    x_goal = x_top - half - spec.run_in
    # End with the front beam mid-tread too: a crossing needs some travel past it to be seen.
    xg = x_goal + profile.ir_front_x_in * math.cos(beta)
    return xc, x_goal + (0.5 * spec.run_in - xg) % spec.run_in


class _Beam:
    """One GP2D12 on the chassis: its readings, its true ranges, and the nosings it crosses.

    A nosing changes side of the beam between two ticks; it is a crossing the sensor sees when the
    nosing lies within an inch of the range read at either tick (not occluded by a nearer step)."""

    def __init__(self, sensor: _Sensor, model: GP2D12Model, surface: StairSurface) -> None:
        self.sensor, self.model, self.surface = sensor, model, surface
        self.nosings = [surface.nosing(k) for k in range(1, surface.stair.steps + 1)]
        self.adc: list[int] = []
        self.distance: list[float] = []
        self._sides: list[float] | None = None
        self._prev_dist = math.inf

    def sense(self, t: float, dt: float, xc: float, zc: float, th: float) -> list[tuple[float, int]]:
        """Read the beam at ``t``; return the nosings it crossed since the last tick, as
        ``(time of the crossing, nosing 1..steps)``."""
        px, pz, dx, dz = self.sensor.ray(xc, zc, th)
        dist = self.surface.raycast(px, pz, dx, dz, MAX_RANGE_IN)
        self.adc.append(self.model.sample(t, dist))
        self.distance.append(dist if math.isfinite(dist) else MAX_RANGE_IN)
        side = [(nx - px) * dz - (nz - pz) * dx for nx, nz in self.nosings]
        crossed = []
        old = self._sides
        if old is not None:
            for k, (was, now) in enumerate(zip(old, side, strict=True)):
                if (was < 0) != (now < 0):
                    nx, nz = self.nosings[k]
                    along = (nx - px) * dx + (nz - pz) * dz
                    if min(abs(along - dist), abs(along - self._prev_dist)) < 1.0:
                        w = was / (was - now) if was != now else 1.0
                        crossed.append((t - dt + w * dt, k + 1))
        self._sides, self._prev_dist = side, dist
        return crossed


class _Motion:
    """The run's motion programme along the stair x: drive at a slowly varying speed, random stops,
    one stop with a nosing between the sensors (and a back-off over it), slips back after given
    nosings. Its draws are made at construction, in a fixed order, so a seed gives one programme."""

    def __init__(
        self, spec: TraceSpec, profile: PlatformProfile, rng: np.random.Generator, xc: float, x_goal: float
    ) -> None:
        self.spec, self.rng = spec, rng
        self.d = -1.0 if spec.mode == "descend" else 1.0
        self.xc, self.x_start, self.x_goal = xc, xc, x_goal
        self.factor = _speed_factor(rng, spec.speed_variation)
        self.stop_at = sorted(float(x) for x in rng.uniform(0.1, 0.9, spec.stops))  # fractions of the way
        slip_after = sorted(int(j) for j in rng.choice(np.arange(2, 4), len(spec.slips)))
        self.slips = list(zip(slip_after, spec.slips, strict=True))
        self.between_at: int | None = int(rng.integers(1, max(2, spec.steps)))
        # How far past the nosing the front beam stops (a fraction of the sensor spacing), and how
        # far it then backs off (a fraction of a step): anywhere in between, not one tuned case.
        self.between_in = float(rng.uniform(0.05, 0.8)) * profile.ir_sensor_offset_in
        self.back_off = float(rng.uniform(0.2, 0.8)) * spec.run_in
        self.state, self.until, self.backing = "drive", 0.0, 0.0
        self.front_nosings_crossed = 0

    def arrived(self) -> bool:
        return (self.x_goal - self.xc) * self.d <= 0

    def stop_for_good(self) -> None:
        self.state, self.until = "stop", math.inf

    def advance(self, t: float, dt: float, th: float, crossings: list[tuple[float, int, int]]) -> None:
        """Move the chassis centre over the tick after ``t`` (pitch ``th``)."""
        spec, d = self.spec, self.d
        v = spec.speed_in_s * self.factor(t)
        done = abs(self.xc - self.x_start) / max(abs(self.x_goal - self.x_start), 1e-9)
        if self.state == "drive":
            if self.stop_at and done >= self.stop_at[0]:
                self.stop_at.pop(0)
                self.state, self.until = "stop", t + float(self.rng.uniform(0.5, 2.0))
            elif (
                spec.stop_between
                and self.between_at is not None
                and _between(crossings, self.between_at)
                and (t - crossings[-1][0]) * v >= self.between_in
            ):
                self.between_at = None
                self.state, self.until = "stop", t + float(self.rng.uniform(0.5, 2.0))
                self.backing = self.back_off if spec.reverse_between else 0.0
            elif (
                self.slips
                and self.front_nosings_crossed >= self.slips[0][0]
                and _mid_tread(crossings, dt, t, v, spec.run_in)
            ):
                _, k = self.slips.pop(0)
                self.state, self.backing = "slip", k * spec.run_in
        if self.state == "stop":
            v = 0.0
            if t >= self.until:
                self.state = "back" if self.backing > 0 else "drive"
        elif self.state in ("slip", "back"):
            move = min((6.0 if self.state == "slip" else 2.5) * dt, self.backing)
            self.backing -= move
            self.xc -= d * move * math.cos(th)
            v = 0.0
            if self.backing <= 1e-9:
                self.state = "drive"
        self.xc += d * v * dt * math.cos(th)


def _between(crossings: list[tuple[float, int, int]], nosing_index: int) -> bool:
    """True while the front has just crossed its ``nosing_index``-th nosing and the rear has not."""
    fronts = [c for c in crossings if c[1] == 0]
    if len(fronts) < nosing_index:
        return False
    last = crossings[-1]
    return last[1] == 0 and len(fronts) == nosing_index


def _mid_tread(crossings, dt, t, v, step_h) -> bool:
    """Half a step past the last crossing: a slip starts from the middle of a tread."""
    return bool(crossings) and v > 0 and (t - crossings[-1][0]) * v >= 0.5 * step_h


def true_events(crossings: list[tuple[float, int, int]]) -> list[TrueEvent]:
    """The thesis's rule applied to exact crossings (module docstring)."""
    events: list[TrueEvent] = []
    pending: int | None = None
    count = 0
    for tc, sensor, _k in sorted(crossings):
        sign = 1 if sensor == 0 else -1
        if pending is None:
            pending, delta = sensor, sign
        elif pending != sensor:
            pending, delta = None, 0
        else:
            pending, delta = None, -sign
        if delta:
            count += delta
            events.append(TrueEvent(tc, delta, count))
    return events


def random_spec(rng: np.random.Generator, mode: Mode | None = None, seed: int | None = None) -> TraceSpec:
    """A draw from issue 3's envelope: rise 6-8.5, run 9-12, height 3-8, speed 2-8 in/s, stops,
    stops with a nosing between the sensors, slips, noise and spikes."""
    mode = mode or str(rng.choice(["flight", "ascend", "descend"]))  # type: ignore[assignment]
    steps = int(rng.integers(8, 13)) if mode == "flight" else int(rng.integers(3, 9))
    slips: tuple[int, ...] = ()
    if mode != "descend" and rng.random() < 0.3 and steps >= 4:
        slips = (int(rng.integers(1, 3)),)
    between = bool(rng.random() < 0.3)
    return TraceSpec(
        rise_in=float(rng.uniform(6.0, 8.5)),
        run_in=float(rng.uniform(9.0, 12.0)),
        steps=steps,
        sensor_height_in=float(rng.uniform(3.0, 8.0)),
        speed_in_s=float(rng.uniform(2.0, 8.0)),
        mode=mode,  # type: ignore[arg-type]
        stops=int(rng.integers(0, 3)),
        stop_between=between,
        reverse_between=between and bool(rng.random() < 0.5),
        slips=slips,
        noise_sd_counts=float(rng.uniform(0.5, 1.0)),
        spike_prob=float(rng.uniform(0.0, 0.01)),
        seed=int(rng.integers(1 << 31)) if seed is None else seed,
    )


def envelope(n: int, seed: int = 0, mode: Mode | None = None) -> list[TraceSpec]:
    rng = np.random.default_rng(seed)
    return [random_spec(rng, mode) for _ in range(n)]


__all__ = [
    "Trace",
    "TraceSpec",
    "TrueEvent",
    "chassis_line",
    "envelope",
    "generate",
    "random_spec",
    "replace",
]
