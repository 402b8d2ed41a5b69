"""Score the stair counter over generated traces of issue 3's envelope; prints one JSON object.

    .venv/bin/python tools/measure_counter.py [--n 300] [--seed 1] [--mode flight|ascend|descend]
        [--counter rules|estimator|both] [--conditions] [--sim 8] [--campaign 200] [--bench]

``--counter``: which stair counter to score (``both``: each on the same traces). The estimator is
given the flight as Set Behavior would (rise and run rounded to whole inches) and, on "flight"
traces, starts "on_flight" (its place within a step unknown). ``--conditions``: issue 12's
disturbances, one condition at a time over the same traces (``CONDITIONS``: surface texture 0-0.05
in RMS, nosing overhang 0-1.25 in and rounding, GP2D12 noise 0.5-2 counts, flat or growing with range).

Per mode: the fraction of traces whose final count is exact, the fraction whose whole event
sequence (signs, in order) is exact, and the detection delay in 20 Hz samples from the true
crossing (the first sensor's beam over the nosing) to the counted event, for matched events.
Descent runs go through ``ipd.core.perception.Perception`` in descend mode (end of world counts the
landing edge); the others through the bare counter. ``--sim K`` also runs K scripted ascents and
K descents per staircase of the simulated world (``ipd.hardware.sim``, flipper geometry) through
``Perception`` and scores the final count against the nosings the front beam passed; ``--bench``
times ``Perception.update`` (the counter's cost inside the 20 Hz tick) in microseconds.
``--campaign N`` runs the first N runs of the Monte Carlo campaign (``ipd.lab.campaign``: the real
behaviour trees in the simulator, random ascents and descents, the campaign's default steps (2-60;
2-20 before 2026-12-22), rise 6-8.5, run 9-12, slips) and reports how often
``steps_counted == steps_true == steps`` and how often the run is a campaign success (that, and
SUCCESS with no hazard).
"""

from __future__ import annotations

import argparse
import json
import statistics
from dataclasses import replace

from ipd.core.profile import ANDROS, StairCounterTuning
from ipd.hardware.sim.tracegen import TraceSpec, envelope, generate

# Issue 12's disturbances: (name, TraceSpec fields). Each replaces the envelope's own noise draw
# (0.5-1 count) where it sets the noise.
CONDITIONS: list[tuple[str, dict]] = [
    ("envelope", {}),
    ("texture 0.025 in", {"texture_rms_in": 0.025}),
    ("texture 0.05 in", {"texture_rms_in": 0.05}),
    ("overhang 0.75 in", {"overhang_in": 0.75}),
    ("overhang 1.25 in", {"overhang_in": 1.25}),
    ("overhang 1 in, rounded 0.25 in", {"overhang_in": 1.0, "nosing_radius_in": 0.25}),
    ("noise 0.5 count", {"noise_sd_counts": 0.5}),
    ("noise 2 counts", {"noise_sd_counts": 2.0}),
    ("noise 0.5 near -> 2 far", {"noise_sd_counts": 0.5, "noise_far_counts": 2.0}),
    (
        "all: texture 0.05, overhang 1.25, noise 2",
        {"texture_rms_in": 0.05, "overhang_in": 1.25, "noise_sd_counts": 2.0},
    ),
    ("drawn: texture 0-0.05, overhang 0-1.25, noise 0.5-2", "drawn"),
]
# The "drawn" condition: per trace, issue 12's ranges drawn uniformly, seeded by the trace's seed.
DRAWN = {"texture_rms_in": (0.0, 0.05), "overhang_in": (0.0, 1.25), "noise_sd_counts": (0.5, 2.0)}


def apply(spec: TraceSpec, change: dict | str) -> TraceSpec:
    """``spec`` under one condition: fixed fields, or ``"drawn"``: each of ``DRAWN`` drawn over its
    range from a stream of the trace's own seed (the same draw for both counters)."""
    if change != "drawn":
        return replace(spec, **change)
    import numpy as np

    rng = np.random.default_rng([spec.seed, 12])
    return replace(spec, **{k: round(float(rng.uniform(lo, hi)), 3) for k, (lo, hi) in DRAWN.items()})


def detect(trace, tuning: StairCounterTuning, counter: str = "rules") -> list[tuple[float, int]]:
    from dataclasses import replace

    from ipd.core.frames import SensorFrame
    from ipd.core.perception import Perception
    from ipd.core.stair_geometry import StairParams

    profile = replace(ANDROS, stair_counter=tuning)
    p = Perception(profile, counter)
    spec = trace.spec
    stairs = StairParams(round(spec.rise_in), round(spec.run_in), spec.steps)  # Set Behavior: whole inches
    start = "on_flight" if spec.mode == "flight" else "approach"
    p.reset("descend" if spec.mode == "descend" else "ascend", stairs, start)
    out = []
    for t, f, r in zip(trace.t, trace.front_adc, trace.rear_adc, strict=True):
        frame = SensorFrame(float(t), ir_front_adc=int(f), ir_rear_adc=int(r), ir_age_s=0.0)
        pc = p.update(frame)
        if pc.step_event:
            out.append((float(t), pc.step_event))
    return out


def score(specs: list[TraceSpec], tuning: StairCounterTuning, counter: str = "rules") -> dict:
    exact = seq_exact = 0
    delays: list[float] = []
    failures = []
    for spec in specs:
        tr = generate(spec)
        det = detect(tr, tuning, counter)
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


def sim_score(k: int, seed: int) -> dict:
    """Final count of scripted climbs in the simulated world against its ground truth."""
    import numpy as np

    from ipd.core.perception import Perception
    from ipd.core.stair_geometry import StairParams
    from ipd.hardware.sim import SimulatedRobot
    from ipd.hardware.sim.scripted import ScriptedClimber, run

    rng = np.random.default_rng(seed)
    out: dict = {}
    for direction in ("ascend", "descend"):
        exact, misses = 0, []
        for i in range(k):
            params = StairParams(
                float(rng.uniform(6.0, 8.5)), float(rng.uniform(9.0, 12.0)), int(rng.integers(3, 13)), 90.0
            )
            robot = SimulatedRobot(params, direction, seed=seed + i)
            climber = ScriptedClimber(robot, catch_at=params.steps)
            ticks = run(robot, climber, 200.0, until=lambda tr, c=climber: c.phase == "done")
            perception = Perception(robot.profile)
            perception.reset(direction)  # type: ignore[arg-type]
            count, drive = 0, 0
            for tk in ticks:  # the drive hint: the command in force while the frame was read
                count = perception.update(tk.frame, drive_sign=drive).step_count
                drive = (tk.command.linear_x_pct > 0) - (tk.command.linear_x_pct < 0)
            truth = ticks[-1].truth.ir_nosings_passed
            if count == truth:
                exact += 1
            else:
                misses.append(
                    {
                        "rise": round(params.rise_in, 2),
                        "run": round(params.run_in, 2),
                        "steps": params.steps,
                        "count": count,
                        "truth": truth,
                    }
                )
        out[direction] = {"runs": k, "count_exact": round(exact / k, 3), "misses": misses[:5]}
    return out


def campaign_score(n: int, seed: int, counter: str = "rules") -> dict:
    """The closed loop: the campaign's own runs (trees + simulator + the drive hint)."""
    from dataclasses import replace

    from ipd.lab.campaign import draw_scenario, run_one

    out: dict = {}
    for i in range(n):
        sc = replace(draw_scenario(seed, i), counter=counter)
        rec = run_one(sc)
        d = out.setdefault(sc.direction, {"runs": 0, "count_exact": 0, "success": 0, "misses": []})
        d["runs"] += 1
        exact = rec.get("steps_counted") == rec.get("steps_true") == sc.steps
        d["count_exact"] += exact
        d["success"] += bool(rec["success"])
        if not exact and len(d["misses"]) < 8:
            d["misses"].append(
                {"run": i, "counted": rec.get("steps_counted"), "truth": rec.get("steps_true")}
            )
    for d in out.values():
        d["count_exact"] = round(d["count_exact"] / d["runs"], 3)
        d["success"] = round(d["success"] / d["runs"], 3)
    return out


def bench(n: int = 20000) -> dict:
    """The counters' cost inside the 20 Hz tick, single calls timed: the bare ``StairEstimator.update``
    and ``StairCounter.update``, and ``Perception.update`` (the whole perception tick, ``Percepts``
    built) with each counter, interleaved call by call over the same frames of a 12-step textured
    ascent with the drive hint, the pitch and the flipper angles (what the closed loop feeds), so all
    four see the same machine load. Median and p99 in microseconds, wall clock and this thread's CPU
    time (what a call costs when the shared machine preempts the process); ``ratio_*``: the
    estimator's CPU median over the rules'. The flight model's one-off build at Set Behavior (a cache
    miss), in ms."""
    import time

    from ipd.core.frames import SensorFrame
    from ipd.core.perception import Perception
    from ipd.core.stair_counter import StairCounter
    from ipd.core.stair_estimator import StairEstimator, flight_model
    from ipd.core.stair_geometry import StairParams

    flight = StairParams(7, 11, 12)
    tr = generate(TraceSpec(mode="ascend", steps=12, speed_in_s=4.0, texture_rms_in=0.05, seed=1))
    rows = list(
        zip(tr.t.tolist(), tr.front_adc.tolist(), tr.rear_adc.tolist(), tr.pitch_deg.tolist(), strict=True)
    )
    flippers = (0.0, 0.0)  # in line with the chassis: the flippers' supports are cast too
    frames = [
        SensorFrame(t, ir_front_adc=f, ir_rear_adc=r, ir_age_s=0.0, pitch_deg=th, compass_age_s=0.0)
        for t, f, r, th in rows
    ]
    est = StairEstimator(ANDROS)
    flight_model.cache_clear()
    t0 = time.perf_counter()
    est.reset(flight, "ascend")
    t_build = time.perf_counter() - t0
    counter = StairCounter()
    perc = {c: Perception(ANDROS, c) for c in ("rules", "estimator")}
    samples: dict[str, tuple[list[float], list[float]]] = {}
    reps = max(1, n // len(rows))
    for _ in range(reps):
        est.reset(flight, "ascend")
        counter.reset()
        for p in perc.values():
            p.reset("ascend", flight)
        for i, (t, f, r, th) in enumerate(rows):
            for name, fn, args in (
                ("estimator_update", est.update, (t, f, r, 50.0, th, flippers)),
                ("rules_update", counter.update, (f, r, 1, th)),
                ("perception_estimator", perc["estimator"].update, (frames[i], 1, 50.0)),
                ("perception_rules", perc["rules"].update, (frames[i], 1, 50.0)),
            ):
                wall, cpu = samples.setdefault(name, ([], []))
                t0, c0 = time.perf_counter(), time.thread_time()
                fn(*args)
                c1, t1 = time.thread_time(), time.perf_counter()
                wall.append(t1 - t0)
                cpu.append(c1 - c0)
    out: dict = {"samples": reps * len(rows)}
    for name, (wall, cpu) in samples.items():
        out[name] = {
            "wall_us_median": _q(wall, 0.5),
            "wall_us_p99": _q(wall, 0.99),
            "cpu_us_median": _q(cpu, 0.5),
            "cpu_us_p99": _q(cpu, 0.99),
        }
    for what in ("update", "perception"):
        e, r = (
            (f"estimator_{what}", f"rules_{what}")
            if what == "update"
            else ("perception_estimator", "perception_rules")
        )
        out[f"ratio_estimator_to_rules_{what}_cpu_median"] = round(
            out[e]["cpu_us_median"] / out[r]["cpu_us_median"], 1
        )
    out["estimator_model_build_ms"] = round(t_build * 1e3, 1)
    return out


def _q(a: list[float], f: float) -> float:
    """The ``f`` quantile of durations in seconds, in microseconds."""
    a = sorted(a)
    return round(a[int(f * (len(a) - 1))] * 1e6, 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60, help="traces per mode")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mode", choices=["flight", "ascend", "descend"], action="append")
    ap.add_argument("--prominence", type=float, default=None, help="override prominence_counts")
    ap.add_argument("--sim", type=int, default=0, help="also K scripted climbs each way in the simulator")
    ap.add_argument("--bench", action="store_true", help="time the counter (us per update)")
    ap.add_argument("--campaign", type=int, default=0, help="also the first N closed-loop campaign runs")
    ap.add_argument("--counter", choices=["rules", "estimator", "both"], default="both")
    ap.add_argument("--conditions", action="store_true", help="issue 12's disturbances, one at a time")
    ap.add_argument("--only", type=int, action="append", help="with --conditions: only CONDITIONS[i]")
    args = ap.parse_args()
    tuning = ANDROS.stair_counter
    if args.prominence is not None:
        tuning = replace(tuning, prominence_counts=args.prominence)
    modes = args.mode or ["flight", "ascend", "descend"]
    result = {"prominence_counts": tuning.prominence_counts}
    counters = ["rules", "estimator"] if args.counter == "both" else [args.counter]
    conditions = CONDITIONS if args.conditions else CONDITIONS[:1]
    if args.conditions and args.only:
        conditions = [CONDITIONS[i] for i in args.only]
    for i, mode in enumerate(modes if args.n > 0 else []):  # --n 0: simulator/campaign only
        specs = envelope(args.n, args.seed + i, mode)
        for name, change in conditions:
            cond = [apply(s, change) for s in specs]
            for counter in counters:
                key = mode if not args.conditions else f"{mode} | {name}"
                result.setdefault(key, {})[counter] = score(cond, tuning, counter)
    if args.sim:
        result["simulator"] = sim_score(args.sim, args.seed)
    if args.campaign:
        result["campaign"] = {c: campaign_score(args.campaign, args.seed, c) for c in counters}
    if args.bench:
        result["bench"] = bench()
    print(json.dumps(result))


if __name__ == "__main__":
    main()
