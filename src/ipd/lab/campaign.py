"""Monte Carlo climb campaign (issue 8): N randomised ascents and descents in the simulated world.

Run ``i`` of a campaign with seed ``S`` owns one integer, its *run seed*, derived from ``(S, i)`` with
numpy's ``SeedSequence``. The run seed draws the scenario (:func:`draw_scenario`) and is also the
simulator's seed, so a run is a pure function of it and one ``ipd sim`` command line reproduces it
(:meth:`Scenario.command`, ``--record`` included). A run is what the service does: the one closed loop
(``ipd.service.closed_loop``) through the Controller, the behaviour started by a Set Behavior datagram
that carries the rise and run in whole inches while the world keeps the drawn fractional ones. The
campaign itself only fans the runs out to an executor (local processes
or a Dask cluster), writes each run as one JSON line when it completes and summarises them
(:func:`summarize`). Ranges and rates: docs/CAMPAIGN.md.
"""

from __future__ import annotations

import json
import re
import shlex
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import asdict, dataclass, replace
from typing import IO, Any

import numpy as np

from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim.noise import Disturbance, parse_disturbance
from ipd.service import simulate

RISE_IN = (6.0, 8.5)  # issue 8
RUN_IN = (9.0, 12.0)  # issue 8
STEPS = (2, 20)  # issue 8, inclusive
START_HEADING_OFF_DEG = 120.0  # issue 8: start heading off the stair heading by up to this much
START_OFFSET_IN = (20.0, 48.0)  # front axle to riser 1 / the edge; > the 16 in flipper, so it starts clear
YAW_SLIP_DEG = (3.0, 15.0)  # a heading kick the skew guard must correct (thesis 3.2.5: < 25 deg recoverable)
BACK_SLIP_STEPS = (1, 2)  # whole steps slid down the flight, inclusive
DEFAULT_SLIP_RATE = 0.25
"""Per run, the chance of one yaw slip and, independently, of one slide down the flight."""
# The flight's surface, drawn after everything above so a run seed gives the same base scenario in
# both worlds and with or without the surface: overhang 0-1.25 in (IBC 1011.5.5), a rounded nosing on
# half the flights (radius up to IBC's 9/16 in), both worlds (issues 12, 13); the belts' traction
# coefficient on the treads (the physics world's); carpet-like texture fixed to the surface, 0-0.05 in
# RMS (issue 12; the kinematic world's beams: the physics world has no texture).
OVERHANG_IN = (0.0, 1.25)
ROUNDED_NOSING_RATE = 0.5
NOSING_RADIUS_IN = (0.125, 0.5625)
FRICTION = (0.6, 1.2)  # ipd.hardware.sim.physics.FRICTION_RANGE: wet stone .. carpet
TEXTURE_RMS_IN = (0.0, 0.05)


def run_seed(campaign_seed: int, index: int) -> int:
    """The run seed of run ``index``: 32 bits of ``SeedSequence([campaign_seed, index])``."""
    return int(np.random.SeedSequence([campaign_seed, index]).generate_state(1, np.uint32)[0])


@dataclass(frozen=True, slots=True)
class Scenario:
    """One run's world, every float rounded so its command line carries the exact value."""

    index: int
    seed: int
    direction: str
    rise_in: float
    run_in: float
    steps: int
    heading_deg: float
    start_offset_in: float
    start_heading_deg: float
    slips: tuple[str, ...]  # ``ipd sim --slip`` specs
    controller: str = "predictive"
    counter: str = ANDROS.counter  # the stair counter (docs/stair_counter.md): "estimator" or "rules"
    world: str = "kinematic"
    overhang_in: float = 0.0  # the flight's surface (both worlds)
    nosing_radius_in: float = 0.0
    friction: float = 1.0  # the physics world's only
    texture_in: float = 0.0  # RMS, the kinematic world's only

    def params(self) -> StairParams:
        return StairParams(self.rise_in, self.run_in, self.steps, self.heading_deg)

    def stair_options(self) -> Any:
        """The physics world's ``StairOptions`` (None in the kinematic world)."""
        if self.world != "physics":
            return None
        from ipd.hardware.sim.physics import StairOptions

        return StairOptions(
            overhang_in=self.overhang_in, nosing_radius_in=self.nosing_radius_in, friction=self.friction
        )

    def surface(self) -> Any:
        """The kinematic world's ``SurfaceSpec`` (None in the physics world or on an ideal flight)."""
        if self.world != "kinematic":
            return None
        return simulate.kinematic_surface(self.seed, self.texture_in, self.overhang_in, self.nosing_radius_in)

    def disturbances(self) -> list[Disturbance]:
        return [parse_disturbance(s) for s in self.slips]

    def command(self) -> str:
        """The ``ipd sim`` command line that runs exactly this scenario and prints its summary."""
        argv = [
            "ipd", "sim", self.direction,
            "--rise", repr(self.rise_in), "--run", repr(self.run_in), "--steps", str(self.steps),
            "--heading", repr(self.heading_deg), "--seed", str(self.seed),
            "--start-offset", repr(self.start_offset_in), "--start-heading", repr(self.start_heading_deg),
        ]  # fmt: skip
        for s in self.slips:
            argv += ["--slip", s]
        if self.controller != "predictive":
            argv += ["--controller", self.controller]
        argv += ["--counter", self.counter]  # always: the profile's default counter has changed before
        if self.world != "kinematic":
            argv += ["--world", self.world, "--overhang", repr(self.overhang_in)]
            argv += ["--nosing-radius", repr(self.nosing_radius_in), "--friction", repr(self.friction)]
        elif self.surface() is not None:
            argv += ["--texture", repr(self.texture_in), "--overhang", repr(self.overhang_in)]
            argv += ["--nosing-radius", repr(self.nosing_radius_in)]
        return shlex.join([*argv, "--json"])


def draw_scenario(
    campaign_seed: int,
    index: int,
    slip_rate: float = DEFAULT_SLIP_RATE,
    controller: str = "predictive",
    counter: str = ANDROS.counter,
    world: str = "kinematic",
    surface: bool = True,
) -> Scenario:
    """Run ``index``'s scenario, drawn from its run seed alone (the draw order is part of the format).
    ``surface`` False: the ideal flight (no overhang, rounding or texture; the campaigns before
    issue 12's draws), the rest of the scenario unchanged."""
    seed = run_seed(campaign_seed, index)
    rng = np.random.default_rng(seed)
    direction = "ascend" if rng.random() < 0.5 else "descend"
    rise = round(float(rng.uniform(*RISE_IN)), 2)
    run = round(float(rng.uniform(*RUN_IN)), 2)
    steps = int(rng.integers(STEPS[0], STEPS[1] + 1))
    heading = round(float(rng.uniform(0.0, 360.0)), 1)
    offset = round(float(rng.uniform(*START_OFFSET_IN)), 1)
    off = float(rng.uniform(-START_HEADING_OFF_DEG, START_HEADING_OFF_DEG))
    start_heading = round((heading + off) % 360.0, 1)
    slips: list[str] = []
    yaw_u, yaw_mag, yaw_sign, yaw_at = rng.random(), rng.uniform(*YAW_SLIP_DEG), rng.random(), rng.random()
    back_u, back_n, back_at = rng.random(), rng.random(), rng.random()
    if yaw_u < slip_rate:
        at = 1 + int(yaw_at * steps)  # nosing 1..steps
        deg = round(float(yaw_mag) * (1 if yaw_sign < 0.5 else -1), 1)
        slips.append(f"yaw:{at}:{deg}")
    if back_u < slip_rate and steps >= 2:
        slips.append(_back_slip(direction, steps, float(back_n), float(back_at)))
    overhang = round(float(rng.uniform(*OVERHANG_IN)), 2)
    rounded, radius = rng.random() < ROUNDED_NOSING_RATE, round(float(rng.uniform(*NOSING_RADIUS_IN)), 3)
    friction = round(float(rng.uniform(*FRICTION)), 2)
    texture = round(float(rng.uniform(*TEXTURE_RMS_IN)), 3) if world == "kinematic" else 0.0
    radius = radius if rounded else 0.0
    if not surface:
        overhang = radius = texture = 0.0
    return Scenario(
        index, seed, direction, rise, run, steps, heading, offset, start_heading, tuple(slips), controller,
        counter, world, overhang, radius, friction, texture,
    )  # fmt: skip


def _back_slip(direction: str, steps: int, u_n: float, u_at: float) -> str:
    """A slide of 1-2 whole steps that stays on the flight: on an ascent from nosing ``at`` in 2..steps
    sliding at most ``at - 1``; on a descent from ``at`` in 1..steps-1 sliding at most ``steps - at``."""
    if direction == "ascend":
        at = 2 + int(u_at * (steps - 1))
        room = at - 1
    else:
        at = 1 + int(u_at * (steps - 1))
        room = steps - at
    lo, hi = BACK_SLIP_STEPS[0], min(BACK_SLIP_STEPS[1], room)
    n = lo + int(u_n * (hi - lo + 1))
    return f"back:{at}:{n}"


def is_success(summary: dict[str, Any]) -> bool:
    """Issue 8: result SUCCESS with the exact step count and no hazard."""
    steps = summary.get("steps")
    return (
        summary.get("result") == "SUCCESS"
        and summary.get("steps_counted") == steps
        and summary.get("steps_true") == steps
        and not summary.get("hazards")
    )


def is_false_success(summary: dict[str, Any]) -> bool:
    """Issue 12's worst outcome: the behaviour said SUCCESS, but the count was wrong (counted or
    true) or the robot did not end at the flight's end (an ascent on the landing, a descent on the
    floor). Hazards do not make a SUCCESS false; they are counted on their own."""
    if summary.get("result") != "SUCCESS":
        return False
    steps = summary.get("steps")
    at_end = summary.get("on_landing") if summary.get("direction") == "ascend" else summary.get("on_floor")
    return summary.get("steps_counted") != steps or summary.get("steps_true") != steps or not at_end


_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?")  # numbers, not the 2 of a stage name "D2.4"


def failure_class(summary: dict[str, Any]) -> str:
    """A failure's group: the behaviour's own reason (numbers blanked), else its hazards, else the
    count error. "" for a success."""
    if is_success(summary):
        return ""
    if summary.get("result") == "ERROR":
        return f"error: {summary.get('reason', '')}".split("\n")[0][:80]
    if summary.get("result") != "SUCCESS":
        reason = _NUMBER.sub("#", summary.get("reason") or "failed")
        return f"failure: {reason} (stage {summary.get('stage_name')})"
    kinds = sorted({h["kind"] for h in summary.get("hazards") or ()})
    if kinds:
        return "hazard: " + ", ".join(kinds)
    return "count error"


def run_one(scenario: Scenario) -> dict[str, Any]:
    """Run one scenario; the record written to runs.jsonl. Never raises: a crash is a run with
    ``result`` "ERROR" and the exception as its reason."""
    try:
        summary = simulate.run_behavior(
            scenario.direction,
            scenario.params(),
            profile=replace(ANDROS, counter=scenario.counter),
            seed=scenario.seed,
            controller=scenario.controller,
            disturbances=scenario.disturbances(),
            start_offset_in=scenario.start_offset_in,
            start_heading_deg=scenario.start_heading_deg,
            world=scenario.world,
            stair_options=scenario.stair_options(),
            surface=scenario.surface(),
        )
    except Exception as exc:  # a bug in a run must not end the campaign
        summary = {"result": "ERROR", "reason": f"{type(exc).__name__}: {exc}", "steps": scenario.steps}
    record: dict[str, Any] = {
        "run": scenario.index,
        "seed": scenario.seed,
        "success": is_success(summary),
        "failure_class": failure_class(summary),
        "scenario": asdict(scenario),
        "reproduce": scenario.command(),
    }
    record["scenario"]["slips"] = list(scenario.slips)
    record.update({k: v for k, v in summary.items() if k not in ("seed",)})
    return record


def run_campaign(
    scenarios: Sequence[Scenario],
    executor: Executor,
    out: IO[str],
    on_done: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Submit every scenario to ``executor``; write each record to ``out`` as one flushed JSON line
    as it completes; return the records sorted by run index."""
    futures = [executor.submit(run_one, s) for s in scenarios]
    records = []
    for fut in as_completed(futures):
        rec = fut.result()
        out.write(json.dumps(rec, sort_keys=True) + "\n")
        out.flush()
        records.append(rec)
        if on_done is not None:
            on_done(rec)
    return sorted(records, key=lambda r: r["run"])


def _rate(recs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = sum(r["success"] for r in recs)
    return {"runs": len(recs), "successes": ok, "success_rate": round(ok / len(recs), 4) if recs else None}


def _by(recs: Iterable[dict[str, Any]], key: Callable[[dict[str, Any]], Any]) -> dict[str, Any]:
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in recs:
        groups.setdefault(str(key(r)), []).append(r)
    return {k: _rate(v) for k, v in sorted(groups.items())}


def _stats(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"mean": None, "p95": None, "max": None}
    a = np.asarray(values, dtype=float)
    return {
        "mean": round(float(a.mean()), 3),
        "p95": round(float(np.percentile(a, 95)), 3),
        "max": round(float(a.max()), 3),
    }


def summarize(records: list[dict[str, Any]], config: dict[str, Any]) -> dict[str, Any]:
    """The campaign's summary.json (every key in docs/CAMPAIGN.md)."""
    ran = [r for r in records if r.get("result") != "ERROR"]
    count_err = Counter(
        r["steps_counted"] - r["steps_true"]
        for r in ran
        if r.get("steps_counted") is not None and r["steps_counted"] != r["steps_true"]
    )
    hazards = Counter(h["kind"] for r in ran for h in r.get("hazards") or ())
    failures = [r for r in records if not r["success"]]
    classes: dict[str, dict[str, Any]] = {}
    for r in failures:
        c = classes.setdefault(r["failure_class"], {"count": 0, "runs": [], "seeds": []})
        c["count"] += 1
        c["runs"].append(r["run"])
        c["seeds"].append(r["seed"])
    heading = [abs(r["final_heading_error_deg"]) for r in ran]
    heading_ok = [abs(r["final_heading_error_deg"]) for r in ran if r["success"]]
    summary = _rate(records)
    summary.update(
        {
            "errors": len(records) - len(ran),
            "by_protocol": _by(ran, lambda r: r.get("protocol")),
            "by_direction": _by(records, lambda r: r["scenario"]["direction"]),
            "by_direction_protocol": _by(ran, lambda r: f"{r['direction']} {r.get('protocol')}"),
            "count_errors": {
                "runs": sum(count_err.values()),
                "by_error": {f"{k:+d}": v for k, v in sorted(count_err.items())},
            },
            "final_heading_error_deg": {"all": _stats(heading), "successes": _stats(heading_ok)},
            "hazards_by_kind": dict(sorted(hazards.items())),
            "runs_with_hazards": sum(1 for r in ran if r.get("hazards")),
            "false_successes": {
                "runs": sum(1 for r in ran if is_false_success(r)),
                "list": [r["run"] for r in ran if is_false_success(r)],
            },
            "runs_with_slips": sum(1 for r in records if r["scenario"]["slips"]),
            "failure_classes": dict(sorted(classes.items(), key=lambda kv: -kv[1]["count"])),
            "failures": [
                {
                    "run": r["run"],
                    "seed": r["seed"],
                    "class": r["failure_class"],
                    "reason": r.get("reason"),
                    "steps": r.get("steps"),
                    "steps_counted": r.get("steps_counted"),
                    "steps_true": r.get("steps_true"),
                    "hazards": [h["kind"] for h in r.get("hazards") or ()],
                    "reproduce": r["reproduce"],
                }
                for r in failures
            ],
            "config": config,
        }
    )
    return summary
