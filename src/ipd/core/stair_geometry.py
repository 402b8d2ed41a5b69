"""Stair geometry: the flight the Set Behavior parameters describe (thesis 3.2.3, fig. 3-5) and its
profile in the vertical plane along the flight axis (thesis appendix B, fig. B-1).

Straight flights only: N risers of equal ``rise`` and treads of equal ``run``; the N-th riser
tops out on the landing. Nosing k (1..N) is the top edge of riser k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ipd.core.profile import PlatformProfile

# What a staircase may be. Plausibility bounds, not climbability (the trees judge that): every
# building stair is far inside them (IBC 1011.5.2: risers 4-7 in, treads at least 11 in; a flight
# rises at most 12 ft between landings, 1011.8, under 40 risers), so a number outside is a mistake
# (centimetres for inches, a swapped field) that is refused before the robot moves.
RISE_IN = (1.0, 24.0)  # one riser, inches
RUN_IN = (1.0, 48.0)  # one tread, inches
STEPS = (1, 200)  # risers in the flight


class InvalidStairs(ValueError):
    """Stair parameters that describe no flight; the message says why, in one line."""


@dataclass(frozen=True, slots=True)
class StairParams:
    """Set Behavior 1/2 parameters (thesis table 3-6): rise and run of one step (in), step count,
    stair heading (compass degrees).

    Build one from a user's or a message's numbers with :meth:`checked`; :meth:`problem` is the one
    check every entry point applies (the CLI's ``--stairs``, the console, Set Behavior, the tree).
    """

    rise_in: float
    run_in: float
    steps: int
    heading_deg: float = 0.0

    def problem(self, *, whole_inches: bool = False) -> str | None:
        """Why these numbers are no flight, or None: finite, within :data:`RISE_IN`,
        :data:`RUN_IN` and :data:`STEPS`, a whole number of steps, a finite heading; with
        ``whole_inches``, rise and run whole inches too, as Set Behavior carries them (unsigned
        integers, thesis table 3-4)."""
        rise, run, steps, heading = self.rise_in, self.run_in, self.steps, self.heading_deg
        numbers = (rise, run, steps)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (*numbers, heading)):
            return f"stairs must be numbers: rise {rise!r}, run {run!r}, steps {steps!r}, heading {heading!r}"
        if not all(math.isfinite(v) for v in numbers):
            return f"stairs must be finite numbers: rise {rise} in, run {run} in, {steps} steps"
        if not (
            RISE_IN[0] <= rise <= RISE_IN[1]
            and RUN_IN[0] <= run <= RUN_IN[1]
            and STEPS[0] <= steps <= STEPS[1]
        ):
            return f"stairs out of range: rise {rise} in, run {run} in, {steps} steps"
        if steps != int(steps):
            return f"steps must be a whole number, got {steps}"
        if whole_inches:
            for name, value in (("rise", rise), ("run", run)):
                if value != int(value):
                    return f"{name} {value:g} in: Set Behavior carries whole inches (thesis table 3-4)"
        if not math.isfinite(heading):
            return "stair heading must be a finite number of degrees"
        return None

    @classmethod
    def checked(
        cls,
        rise_in: float,
        run_in: float,
        steps: float,
        heading_deg: float = 0.0,
        *,
        whole_inches: bool = False,
    ) -> StairParams:
        """The flight these numbers describe, heading normalised to 0..360; raises
        :class:`InvalidStairs` with :meth:`problem`'s reason."""
        reason = cls(rise_in, run_in, steps, heading_deg).problem(whole_inches=whole_inches)  # type: ignore[arg-type]
        if reason:
            raise InvalidStairs(reason)
        return cls(float(rise_in), float(run_in), int(steps), float(heading_deg) % 360.0)

    @property
    def pitch_deg(self) -> float:
        """beta = atan(rise / run) (thesis fig. 3-5)."""
        return math.degrees(math.atan2(self.rise_in, self.run_in))

    @property
    def step_length_in(self) -> float:
        """Length of one step along the stair line: sqrt(rise^2 + run^2)."""
        return math.hypot(self.rise_in, self.run_in)

    @property
    def length_in(self) -> float:
        """L = steps * sqrt(rise^2 + run^2) (thesis fig. 3-5)."""
        return self.steps * self.step_length_in


def choose_protocol(params: StairParams, profile: PlatformProfile) -> int:
    """The protocol arbiter (thesis 3.2.6): L < critical length -> protocol 1, otherwise 2.

    The thesis says "less than" for 1 and "greater than" for 2 and also that a flight "equal to or
    less than" the critical length lacks room for protocol 2; so L == critical takes protocol 1.
    """
    return 1 if params.length_in <= profile.critical_length_in else 2


@dataclass(frozen=True, slots=True)
class Staircase:
    """The stair profile in the (x, z) plane: floor z=0 for x < x0, riser k at x0 + (k-1)*run,
    tread k at z = k*rise, the landing at z = steps*rise from the last riser on."""

    rise_in: float
    run_in: float
    steps: int
    x0_in: float = 0.0

    @classmethod
    def from_params(cls, params: StairParams, x0_in: float = 0.0) -> Staircase:
        return cls(params.rise_in, params.run_in, params.steps, x0_in)

    @property
    def landing_x_in(self) -> float:
        """x of the landing edge (the last nosing)."""
        return self.x0_in + (self.steps - 1) * self.run_in

    @property
    def landing_z_in(self) -> float:
        return self.steps * self.rise_in

    def nosing(self, k: int) -> tuple[float, float]:
        """Nosing k, 1..steps: the top edge of riser k."""
        return self.x0_in + (k - 1) * self.run_in, k * self.rise_in

    def height(self, x: float) -> float:
        """Surface height at horizontal position x (the top of whatever is under x)."""
        if x < self.x0_in:
            return 0.0
        k = int((x - self.x0_in) // self.run_in) + 1
        return min(k, self.steps) * self.rise_in

    def steps_below(self, x: float) -> int:
        """Number of nosings at or behind x: 0 on the floor, ``steps`` on the landing."""
        if x < self.x0_in:
            return 0
        return min(int((x - self.x0_in) // self.run_in) + 1, self.steps)

    def raycast(self, px: float, pz: float, dx: float, dz: float, max_range: float) -> float:
        """Distance along the unit ray (dx, dz) from (px, pz) to the first stair surface, or inf.

        Only the few segments under the ray's span are tested: treads and the floor are horizontal,
        risers vertical, so each test is one division (thesis appendix B, eqs. B-1..B-7, solved as
        a ray/segment intersection instead of the per-segment trigonometry).
        """
        best = math.inf
        x_end = px + dx * max_range
        xa, xb = (px, x_end) if px <= x_end else (x_end, px)
        run, rise, x0, n = self.run_in, self.rise_in, self.x0_in, self.steps
        # Horizontal surfaces: surface index k in 0..n (0 = floor, n = landing).
        if dz != 0.0:
            k_lo = 0 if xa < x0 else min(n, int((xa - x0) // run) + 1)
            k_hi = 0 if xb < x0 else min(n, int((xb - x0) // run) + 1)
            for k in range(k_lo, k_hi + 1):
                s = (k * rise - pz) / dz
                if 0.0 <= s < best:
                    x = px + dx * s
                    left = -math.inf if k == 0 else x0 + (k - 1) * run
                    right = x0 if k == 0 else (math.inf if k == n else x0 + k * run)
                    if left <= x <= right:
                        best = s
        # Vertical risers: riser k in 1..n at x0 + (k-1)*run, from (k-1)*rise to k*rise.
        if dx != 0.0:
            r_lo = max(1, math.ceil((xa - x0) / run) + 1)
            r_hi = min(n, math.floor((xb - x0) / run) + 1)
            for k in range(r_lo, r_hi + 1):
                s = (x0 + (k - 1) * run - px) / dx
                if 0.0 <= s < best:
                    z = pz + dz * s
                    if (k - 1) * rise <= z <= k * rise:
                        best = s
        return best if best <= max_range else math.inf
