"""Cross-check the stair counter on a second, deliberately minimal appendix-B generator.

`ipd.hardware.sim.tracegen` models transitions, stops and slips; this one does none of that and shares none of
its code, so a counter tuned to tracegen's quirks would show it here. The sensors ride on a chassis
resting on the nosings (thesis appendix B: beams perpendicular to the stair line, 1 in apart),
moving at a speed that wanders within +-30 %, sampled at 20 Hz; counts through the inverse GP2D12
calibration with Gaussian noise and spikes. Prints one JSON object.

    python tools/crosscheck_counter.py [--n 300] [--seed 1]
"""

from __future__ import annotations

import argparse
import json
import math
import random

from ipd.core.calibration import gp2d12_adc
from ipd.core.profile import ANDROS
from ipd.core.stair_counter import StairCounter
from ipd.core.stair_geometry import Staircase


def flight_trace(
    rise: float,
    run: float,
    steps: int,
    height: float,
    speed: float,
    rng: random.Random,
    noise: float,
    spikes: float,
) -> list[tuple[int, int]]:
    """(front, rear) counts from before nosing 1 to past nosing ``steps``, on the stair line."""
    stairs = Staircase(rise, run, steps + 2, 0.0)
    beta = math.atan2(rise, run)
    ux, uz = math.cos(beta), math.sin(beta)  # along the stair line
    nx, nz = math.sin(beta), -math.cos(beta)  # the beams: perpendicular to it, downwards
    x1, z1 = stairs.nosing(1)
    step = math.hypot(rise, run)
    s, s_end, v = -0.6 * step, (steps - 0.4) * step, speed
    cal = ANDROS.gp2d12
    rows = []
    while s < s_end:
        sample = []
        for offset in (0.0, -ANDROS.ir_sensor_offset_in):  # front, rear
            d = stairs.raycast(
                x1 + (s + offset) * ux - height * nx, z1 + (s + offset) * uz - height * nz, nx, nz, 40.0
            )
            c = gp2d12_adc(d, cal) + rng.gauss(0.0, noise)
            if rng.random() < spikes:
                c = rng.randint(cal.adc_min, cal.adc_max)
            sample.append(int(min(cal.adc_max, max(0, round(c)))))
        rows.append((sample[0], sample[1]))
        v = max(0.7 * speed, min(1.3 * speed, v + rng.gauss(0.0, 0.3)))
        s += v / ANDROS.tick_hz
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    misses = []
    for i in range(args.n):
        case = {
            "rise_in": round(rng.uniform(6.0, 8.5), 2),
            "run_in": round(rng.uniform(9.0, 12.0), 2),
            "steps": rng.randint(2, 15),
            "height_in": round(rng.uniform(3.0, 8.0), 2),
            "speed_in_s": round(rng.uniform(2.0, 8.0), 2),
            "noise_counts": round(rng.uniform(0.0, 1.5), 2),
            "spike_prob": rng.choice((0.0, 0.002, 0.01)),
        }
        rows = flight_trace(
            case["rise_in"], case["run_in"], case["steps"], case["height_in"], case["speed_in_s"],
            random.Random(i), case["noise_counts"], case["spike_prob"],
        )  # fmt: skip
        counter = StairCounter(ANDROS.stair_counter)
        for front, rear in rows:
            counter.update(front, rear)
        if counter.count != case["steps"]:
            misses.append({**case, "counted": counter.count})
    print(
        json.dumps(
            {
                "traces": args.n,
                "exact": args.n - len(misses),
                "exact_rate": round(1 - len(misses) / args.n, 4),
                "misses": misses,
            }
        )
    )


if __name__ == "__main__":
    main()
