"""The Andros embedded controller's command path: sampled at 5 Hz, acting 0.2 s late (thesis 2.1, 5).

Sample instants are k / link_rate_hz on the virtual clock; a sample at instant ts takes the last
command written at a time <= ts, and that command drives the actuators from ts + lag. Times are
computed as exact quotients (k / rate, (k + lag * rate) / rate) so that they compare equal to tick
times computed the same way (i / tick_hz): a stop written on a link instant acts exactly ``lag`` late.
"""

from __future__ import annotations

import math
from collections import deque

from ipd.core.frames import STOP, ActuatorCommand


class ActuationLink:
    """Queues sampled commands and hands them over when they take effect."""

    def __init__(self, rate_hz: float, lag_s: float) -> None:
        self.rate_hz = rate_hz
        self.lag_s = lag_s
        self._lag_samples = lag_s * rate_hz
        self._k = 0  # index of the next sample instant
        self.latest: ActuatorCommand = STOP
        self.effective: ActuatorCommand = STOP
        self._pending: deque[tuple[float, ActuatorCommand]] = deque()
        self.sent = 0

    def start_at(self, t: float) -> None:
        """The first sample is the first link instant at or after ``t`` (the clock may start anywhere)."""
        k = max(0, math.ceil(t * self.rate_hz))
        while k > 0 and (k - 1) / self.rate_hz >= t:
            k -= 1
        while k / self.rate_hz < t:
            k += 1
        self._k = k

    def next_sample_t(self) -> float:
        return self._k / self.rate_hz

    def next_effect_t(self) -> float:
        return self._pending[0][0] if self._pending else math.inf

    def take_sample(self) -> None:
        """Take the sample at the next instant (the caller has advanced the clock to it)."""
        te = (self._k + self._lag_samples) / self.rate_hz
        self._pending.append((te, self.latest))
        self._k += 1
        self.sent += 1

    def apply_due(self) -> None:
        """The oldest pending command takes effect (the caller is at its effect time)."""
        self.effective = self._pending.popleft()[1]
