"""A model of a GP2D12 read through the TLC545 at 20 Hz, for the simulator and the trace generator.

Pure and seeded: the same seed and distances give the same counts. The sensor refreshes its output
at its own rate (31.25 Hz nominal, with jitter, thesis 2.3.1) and the board polls it at the tick:
a value may be skipped, or, when the sensor is slower than the poll, read twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ipd.core.calibration import gp2d12_adc
from ipd.core.profile import GP2D12Calibration


@dataclass(frozen=True, slots=True)
class IRNoise:
    """Noise of one reading: Gaussian in ADC counts, plus rare single-sample spikes.

    ``sd_far_counts``: the sd at the far end of the datasheet range (80 cm), growing linearly in
    distance from ``sd_counts`` at its near end (10 cm): the reflected spot dims with range, so the
    output's noise grows (issue 12: 0.5-2 counts). ``None``: the same sd at every range.
    """

    sd_counts: float = 0.7
    spike_prob: float = 0.0
    update_jitter: float = 0.1  # relative jitter of the sensor's own refresh period
    sd_far_counts: float | None = None

    def sd_at(self, distance_in: float, cal: GP2D12Calibration) -> float:
        """The noise sd in counts at ``distance_in``."""
        if self.sd_far_counts is None:
            return self.sd_counts
        w = (distance_in - cal.range_min_in) / (cal.range_max_in - cal.range_min_in)
        return self.sd_counts + (self.sd_far_counts - self.sd_counts) * min(max(w, 0.0), 1.0)


class GP2D12Model:
    """Turns the true beam distance at each poll into the ADC count the board would report."""

    def __init__(
        self, cal: GP2D12Calibration, noise: IRNoise, rng: np.random.Generator, phase_s: float | None = None
    ) -> None:
        self.cal = cal
        self.noise = noise
        self.rng = rng
        self._period = 1.0 / cal.update_hz
        self._next_update = float(rng.uniform(0.0, self._period)) if phase_s is None else phase_s
        self._prev_t: float | None = None
        self._prev_d = 0.0
        self._held: int | None = None

    def sample(self, t: float, distance_in: float) -> int:
        """The count read at poll time ``t``, given the true distance now (inf = nothing in range)."""
        d = min(distance_in, self.cal.range_max_in * 1.5) if math.isfinite(distance_in) else 60.0
        if self._prev_t is None:
            self._prev_t, self._prev_d = t, d
            self._next_update = t
        t_update = None
        while self._next_update <= t:
            t_update = self._next_update
            jitter = 1.0 + self.noise.update_jitter * float(self.rng.uniform(-1.0, 1.0))
            self._next_update += self._period * jitter
        if t_update is not None or self._held is None:
            # The distance at the sensor's own update instant, interpolated between polls.
            if t_update is not None and t > self._prev_t:
                w = (t_update - self._prev_t) / (t - self._prev_t)
                d_at = self._prev_d + (d - self._prev_d) * min(max(w, 0.0), 1.0)
            else:
                d_at = d
            sd = self.noise.sd_at(d_at, self.cal)
            counts = gp2d12_adc(d_at, self.cal) + sd * float(self.rng.standard_normal())
            if self.noise.spike_prob and float(self.rng.random()) < self.noise.spike_prob:
                counts = float(self.rng.integers(self.cal.adc_min, self.cal.adc_max + 1))
            self._held = int(min(max(round(counts), 0), self.cal.adc_max))
        self._prev_t, self._prev_d = t, d
        return self._held
