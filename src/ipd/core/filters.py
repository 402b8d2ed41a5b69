"""Streaming filters of the stair counter and the heading (thesis 2.3.1, 2.3.3).

Each takes one sample a tick, O(1) work and no allocation per sample (a fixed ring buffer), and
returns ``None`` until it has seen enough samples (warm-up).
"""

from __future__ import annotations


class MedianFilter:
    """Running median of the last ``n`` samples (thesis 2.3.1: n = 3, fig. 2-9).

    Suppresses single-sample impulse noise while keeping edges. For an even window the lower of the
    two middle values is taken, so the output is always a sample that was seen.
    """

    __slots__ = ("_buf", "_count", "_i", "_sorted", "n")

    def __init__(self, n: int = 3) -> None:
        if n < 1:
            raise ValueError("window must be >= 1")
        self.n = n
        self._buf = [0.0] * n
        self._sorted = [0.0] * n
        self._i = 0
        self._count = 0

    def reset(self) -> None:
        self._i = 0
        self._count = 0

    def update(self, x: float) -> float | None:
        self._buf[self._i] = x
        self._i = (self._i + 1) % self.n
        if self._count < self.n:
            self._count += 1
            if self._count < self.n:
                return None
        if self.n == 3:  # the thesis's case, without sorting
            a, b, c = self._buf
            if a > b:
                a, b = b, a
            return b if b <= c else (c if a <= c else a)
        s = self._sorted
        s[:] = self._buf  # slice assignment into a preallocated list: no new list
        s.sort()
        return s[(self.n - 1) // 2]


class FirstDifference:
    """x[k] - x[k-1]: the thesis's derivative of the stair data at constant speed (2.3.1)."""

    __slots__ = ("_prev",)

    def __init__(self) -> None:
        self._prev: float | None = None

    def reset(self) -> None:
        self._prev = None

    def update(self, x: float) -> float | None:
        prev, self._prev = self._prev, x
        return None if prev is None else x - prev


class HeadingMedian:
    """The 3-element median of compass headings (thesis 2.3.3) that does not break at north.

    Headings are unwrapped against the previous sample before the median, so 359, 1, 0 gives 0, not
    the 1-ish mean of a naive sort across the wrap.
    """

    __slots__ = ("_median", "_unwrapped")

    def __init__(self, n: int = 3) -> None:
        self._median = MedianFilter(n)
        self._unwrapped: float | None = None

    def reset(self) -> None:
        self._median.reset()
        self._unwrapped = None

    def update(self, heading_deg: float) -> float | None:
        if self._unwrapped is None:
            self._unwrapped = heading_deg
        else:
            step = (heading_deg - self._unwrapped + 180.0) % 360.0 - 180.0
            self._unwrapped += step
        m = self._median.update(self._unwrapped)
        return None if m is None else m % 360.0
