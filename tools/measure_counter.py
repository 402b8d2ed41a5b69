"""Score the stair counter over generated traces of issue 3's envelope; prints one JSON object.

    .venv/bin/python tools/measure_counter.py [--n 60] [--seed 1] [--mode flight|ascend|descend]

Per mode: the fraction of traces whose final count is exact, the fraction whose whole event
sequence (signs, in order) is exact, and the detection delay in 20 Hz samples from the true
crossing (the first sensor's beam over the nosing) to the counted event, for matched events.
Descent runs go through ``ipd.perception.Perception`` in descend mode (end of world counts the
landing edge); the others through the bare counter.
"""

from __future__ import annotations

import argparse
import json
import statistics

from ipd.profile import ANDROS, StairCounterTuning
from ipd.tracegen import TraceSpec, envelope, generate


def detect(trace, tuning: StairCounterTuning) -> list[tuple[float, int]]:
    from dataclasses import replace

    from ipd.frames import SensorFrame
    from ipd.perception import Perception

    profile = replace(ANDROS, stair_counter=tuning)
    p = Perception(profile)
    p.reset("descend" if trace.spec.mode == "descend" else "ascend")
    out = []
    for t, f, r in zip(trace.t, trace.front_adc, trace.rear_adc, strict=True):
        frame = SensorFrame(float(t), ir_front_adc=int(f), ir_rear_adc=int(r), ir_age_s=0.0)
        pc = p.update(frame)
        if pc.step_event:
            out.append((float(t), pc.step_event))
    return out


def score(specs: list[TraceSpec], tuning: StairCounterTuning) -> dict:
    exact = seq_exact = 0
    delays: list[float] = []
    failures = []
    for spec in specs:
        tr = generate(spec)
        det = detect(tr, tuning)
        true = [(e.t, e.delta) for e in tr.events]
        if sum(d for _, d in det) == tr.count:
            exact += 1
        else:
            failures.append(spec.seed)
        if [d for _, d in det] == [d for _, d in true]:
            seq_exact += 1
            delays += [(td - tt) / ANDROS.tick_s for (td, _), (tt, _) in zip(det, true, strict=True)]
    n = len(specs)
    return {
        "traces": n,
        "count_exact": round(exact / n, 3),
        "events_exact": round(seq_exact / n, 3),
        "delay_samples_median": round(statistics.median(delays), 2) if delays else None,
        "delay_samples_p95": round(sorted(delays)[int(0.95 * (len(delays) - 1))], 2) if delays else None,
        "delay_samples_max": round(max(delays), 2) if delays else None,
        "failed_seeds": failures[:10],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60, help="traces per mode")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mode", choices=["flight", "ascend", "descend"], action="append")
    ap.add_argument("--prominence", type=float, default=None, help="override prominence_counts")
    args = ap.parse_args()
    tuning = ANDROS.stair_counter
    if args.prominence is not None:
        from dataclasses import replace

        tuning = replace(tuning, prominence_counts=args.prominence)
    modes = args.mode or ["flight", "ascend", "descend"]
    result = {"prominence_counts": tuning.prominence_counts}
    for i, mode in enumerate(modes):
        result[mode] = score(envelope(args.n, args.seed + i, mode), tuning)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
