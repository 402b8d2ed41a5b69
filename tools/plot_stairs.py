"""PNG like thesis fig. 4-3: a sensor's reading, its second difference, the threshold, the counted steps.

    .venv/bin/python tools/plot_stairs.py TRACE.csv out.png        # a logged trace (ipd stairs format)
    .venv/bin/python tools/plot_stairs.py --generate out.png [--seed 3]

Needs the ``plot`` extra (matplotlib, Agg backend).
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from ipd.cli.stairs import read_trace
from ipd.core.frames import SensorFrame
from ipd.core.perception import Perception
from ipd.core.profile import ANDROS


def plot(rows: list[tuple[float, int, int]], out: str) -> None:
    p = Perception(ANDROS)
    p.reset("ascend")
    t, adc, d2, steps = [], [], [], []
    for ti, f, r in rows:
        pc = p.update(SensorFrame(ti, ir_front_adc=f, ir_rear_adc=r, ir_age_s=0.0))
        t.append(ti)
        adc.append(f)
        d2.append(pc.d2_front)
        if pc.step_event:
            steps.append((ti, pc.step_event, pc.step_count))
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.plot(t, adc, color="navy", label="front IR reading (ADC counts)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("ADC counts")
    ax2 = ax.twinx()
    ax2.plot(t, d2, color="red", lw=0.8, label="2nd difference (thesis chain)")
    thr = ANDROS.stair_counter.threshold
    ax2.axhline(thr, color="red", ls="--", lw=0.8, label=f"thesis threshold {thr}")
    ax2.set_ylabel("second difference (counts/sample²)")
    for ts, delta, count in steps:
        ax.axvline(ts, color="green" if delta > 0 else "orange", lw=1.2)
        ax.text(ts, max(adc), f"{count}", color="green", ha="center", va="bottom")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="lower right", fontsize=8)
    ax.set_title("Stair data and second difference; vertical lines: counted steps")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+", help="TRACE.csv OUT.png, or OUT.png with --generate")
    ap.add_argument("--generate", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    if args.generate:
        from ipd.hardware.sim.tracegen import TraceSpec, generate

        tr = generate(TraceSpec(mode="flight", steps=10, speed_in_s=4.0, seed=args.seed))
        rows = [(float(a), int(b), int(c)) for a, b, c in zip(tr.t, tr.front_adc, tr.rear_adc, strict=True)]
        plot(rows, args.paths[-1])
    else:
        plot(read_trace(args.paths[0]), args.paths[1])


if __name__ == "__main__":
    main()
