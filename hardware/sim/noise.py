"""Sensor noise and scripted disturbances of the simulated stair world (issue 4)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ipd.core.ir_model import IRNoise

# A slide down the flight longer than the longest staircase the IPD takes (200 steps, the Set
# Behavior check in ipd.service.controller) would leave the stairs.
MAX_SLIDE_STEPS = 200.0


@dataclass(frozen=True, slots=True)
class SimNoise:
    """Noise of every simulated sensor; ``SimNoise.none()`` is a clean world.

    Compass figures are the TCM2-20's (thesis 2.3.3): 0.5 deg RMS level, 1 deg on an incline; the
    incline figure applies once the chassis pitch exceeds ``compass_incline_deg``. IR noise is in
    ADC counts (``ipd.core.ir_model``); spikes are single-sample random counts.
    """

    ir_sd_counts: float = 0.7
    ir_spike_prob: float = 0.001
    ir_update_jitter: float = 0.1
    compass_sd_level_deg: float = 0.5
    compass_sd_incline_deg: float = 1.0
    compass_incline_deg: float = 5.0
    tilt_sd_deg: float = 0.2  # TCM2 pitch and roll (engineering estimate)
    dwt_sd_v: float = 0.005  # DWT wiper noise before the TLC545 (engineering estimate)
    ir_sd_far_counts: float | None = None  # IR noise at 80 cm (``IRNoise.sd_far_counts``; None: flat)

    @classmethod
    def none(cls) -> SimNoise:
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0)

    def ir(self) -> IRNoise:
        return IRNoise(self.ir_sd_counts, self.ir_spike_prob, self.ir_update_jitter, self.ir_sd_far_counts)


@dataclass(frozen=True, slots=True)
class YawSlip:
    """A heading kick of ``deg`` (+ clockwise) at time ``at_t`` or when the robot's front axle first
    reaches nosing ``at_step`` (ground-truth step index); exactly one of the two."""

    deg: float
    at_t: float | None = None
    at_step: int | None = None


@dataclass(frozen=True, slots=True)
class LinearSlip:
    """The robot slides ``steps`` steps down the flight (``steps * run`` inches along the axis) at
    ``speed_in_s``, starting at ``at_t`` or when the front axle first reaches nosing ``at_step``.

    Down the flight is backwards on an ascent, forwards on a descent. The slide is a motion, not a
    jump, so the IR beams sweep the nosings they pass and the stair counter can see them. While it
    lasts the tracks have no traction: commanded motion turns them (odometry) but moves nothing.
    """

    steps: float
    at_t: float | None = None
    at_step: int | None = None
    speed_in_s: float = 6.0


Device = Literal["ir", "dwt", "compass"]


@dataclass(frozen=True, slots=True)
class SensorDropout:
    """``device`` ("ir", "dwt" or "compass") delivers nothing new from ``at_t`` for ``duration_s``."""

    device: Device
    at_t: float
    duration_s: float


Disturbance = YawSlip | LinearSlip | SensorDropout


def parse_disturbance(spec: str) -> YawSlip | LinearSlip:
    """One slip spec (``yaw:STEP:DEG``, ``back:STEP:STEPS`` or ``KIND@T:AMOUNT``) -> a YawSlip or LinearSlip.

    The form ``ipd sim --slip`` and the campaign's run lines use; a bad spec raises ValueError.
    """
    kind, sep, rest = spec.partition("@")
    at_t = at_step = None
    try:
        if sep:
            when, _, amount = rest.partition(":")
            at_t = float(when)
        else:
            kind, when, amount = spec.split(":")
            at_step = int(when)
        value = float(amount)
    except ValueError:
        raise ValueError(
            f"bad --slip {spec!r}: expected yaw:STEP:DEG, back:STEP:STEPS or KIND@T:AMOUNT"
        ) from None
    if not math.isfinite(value) or (at_t is not None and not (math.isfinite(at_t) and at_t >= 0)):
        raise ValueError(f"bad --slip {spec!r}: T must be a finite time >= 0 s and the amount finite")
    if at_step is not None and at_step < 1:
        raise ValueError(f"bad --slip {spec!r}: STEP is a nosing, 1 or more")
    if kind == "yaw":
        if abs(value) > 180.0:  # a kick of more than half a turn is the other way round
            raise ValueError(f"bad --slip {spec!r}: DEG must be -180..180")
        return YawSlip(value, at_t=at_t, at_step=at_step)
    if kind == "back":
        if not 0 < value <= MAX_SLIDE_STEPS:
            raise ValueError(f"bad --slip {spec!r}: STEPS must be more than 0 and at most {MAX_SLIDE_STEPS}")
        return LinearSlip(value, at_t=at_t, at_step=at_step)
    raise ValueError(f"bad --slip {spec!r}: kind must be 'yaw' or 'back'")
