"""Monte Carlo climb campaign (issue 8): N randomised ascents and descents in the simulated world.

Run ``i`` of a campaign with seed ``S`` owns one integer, its *run seed*, derived from ``(S, i)`` with
numpy's ``SeedSequence``. The run seed draws the scenario (:func:`draw_scenario`) and is also the
simulator's seed, so a run is a pure function of it and one ``ipd sim`` command line reproduces it
(:meth:`Scenario.command`, ``--record`` included). A run is what the service does: the one closed loop
(``ipd.service.closed_loop``) through the Controller, the behaviour started by a Set Behavior datagram
that carries the rise and run in whole inches while the world keeps the drawn fractional ones. The
campaign itself only fans the runs out to an executor (local processes, :class:`LocalPool`, or a Dask
cluster), writes each run as one JSON line when it completes and summarises them
(:func:`summarize`). A run whose worker process dies (the OOM killer, a signal) is an ERROR record
naming the death; the other runs go on. Ranges and rates: docs/CAMPAIGN.md.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import re
import shlex
import signal
import threading
from collections import Counter, deque
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import asdict, dataclass, replace
from multiprocessing.connection import wait
from typing import IO, Any

import numpy as np

from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim.noise import Disturbance, parse_disturbance
from ipd.service import simulate

RISE_IN = (6.0, 8.5)  # issue 8
RUN_IN = (9.0, 12.0)  # issue 8
STEPS = (2, 60)  # issue 12 ("Stairs 2-60 steps"; issue 8 drew 2-20: `--steps 2-20`), inclusive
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
    steps_range: tuple[int, int] = STEPS,
) -> Scenario:
    """Run ``index``'s scenario, drawn from its run seed alone (the draw order is part of the format).
    ``surface`` False: the ideal flight (no overhang, rounding or texture; the campaigns before
    issue 12's draws), the rest of the scenario unchanged. ``steps_range`` (inclusive) changes the
    step count only (and the slips' nosings, which scale with it); every other draw stays."""
    seed = run_seed(campaign_seed, index)
    rng = np.random.default_rng(seed)
    direction = "ascend" if rng.random() < 0.5 else "descend"
    rise = round(float(rng.uniform(*RISE_IN)), 2)
    run = round(float(rng.uniform(*RUN_IN)), 2)
    steps = int(rng.integers(steps_range[0], steps_range[1] + 1))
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
        summary = error_summary(scenario, f"{type(exc).__name__}: {exc}")
    return make_record(scenario, summary)


def error_summary(scenario: Scenario, reason: str) -> dict[str, Any]:
    """The summary of a run that did not finish: result ERROR, ``reason`` why."""
    return {"result": "ERROR", "reason": reason, "steps": scenario.steps}


def make_record(scenario: Scenario, summary: dict[str, Any]) -> dict[str, Any]:
    """The runs.jsonl record of ``scenario`` with its run's ``summary``."""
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
    as it completes; return the records sorted by run index. A run the executor could not finish
    (its worker died: :class:`WorkerDied`, Dask's ``KilledWorker``, a broken pool) is an ERROR record
    with that reason; the campaign goes on."""
    futures = {executor.submit(run_one, s): s for s in scenarios}
    records = []
    for fut in as_completed(futures):
        try:
            rec = fut.result()
        except Exception as exc:
            rec = make_record(futures[fut], error_summary(futures[fut], f"{type(exc).__name__}: {exc}"))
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


class WorkerDied(RuntimeError):
    """A :class:`LocalPool` worker process ended while it ran a task (a signal, ``os._exit``)."""

    def __init__(self, exitcode: int | None) -> None:
        self.exitcode = exitcode
        super().__init__(f"worker process died ({describe_exit(exitcode)})")


def describe_exit(exitcode: int | None) -> str:
    """A process's exit code in words: "killed by SIGKILL", "exit code 3"."""
    if exitcode is not None and exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


def _worker(conn: Any) -> None:
    """A :class:`LocalPool` process: run each ``(fn, args, kwargs)`` received, send back ``(ok, value)``.
    SIGINT is the campaign's to handle (a terminal's Ctrl-C reaches the whole process group)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        fn, args, kwargs = task
        try:
            reply = (True, fn(*args, **kwargs))
        except BaseException as exc:  # SystemExit too: the task failed, the worker lives on
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # an unpicklable result or exception
            conn.send((False, RuntimeError(f"cannot send the result back: {type(exc).__name__}: {exc}")))


class _Slot:
    __slots__ = ("conn", "future", "process")

    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.future: Future[Any] | None = None


class LocalPool(Executor):
    """Local worker processes, one task each at a time, that survive their own deaths: when a worker
    process dies (the OOM killer, a signal, ``os._exit``) the task it ran fails with
    :class:`WorkerDied` naming how, a new process takes its place and every other task runs on
    undisturbed. (``ProcessPoolExecutor`` instead breaks: every pending task fails.)
    ``shutdown(cancel_futures=True)`` also terminates the workers still running a task: a stopped
    campaign does not wait for its runs in flight."""

    def __init__(self, max_workers: int, mp_context: Any = None) -> None:
        if max_workers < 1:
            raise ValueError("max_workers must be at least 1")
        self._ctx = mp_context or multiprocessing.get_context()
        self._n = max_workers
        self._pending: deque[tuple[Future[Any], Callable[..., Any], tuple, dict]] = deque()
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = self._ctx.Pipe(duplex=False)
        self._closing = False
        self._terminate = False
        self._woken = False  # a wake-up is in the pipe: one is enough, the pipe never fills
        self._slots: list[_Slot] = []  # the workers; changed under the lock
        self._thread: threading.Thread | None = None
        self.deaths: list[str] = []
        """How each worker that died while running a task ended, in order."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        fut: Future[Any] = Future()
        with self._lock:
            if self._closing:
                raise RuntimeError("cannot submit to a LocalPool after shutdown")
            self._pending.append((fut, fn, args, kwargs))
            if len(self._slots) < min(self._n, len(self._pending)):
                # Forked here, from the caller's thread, as ProcessPoolExecutor does: only a
                # replacement for a dead worker is forked from the dispatcher thread.
                self._slots.append(_Slot(self._ctx))
            if self._thread is None:
                self._thread = threading.Thread(target=self._dispatch, name="LocalPool", daemon=True)
                self._thread.start()
            if not self._woken:
                self._woken = True
                self._wake_w.send(None)
        return fut

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._closing = True
            if cancel_futures:
                self._terminate = True
                while self._pending:
                    self._pending.popleft()[0].cancel()
            self._wake_w.send(None)
            thread = self._thread
        if wait and thread is not None:
            thread.join()

    def _next_task(self) -> tuple[Future[Any], Callable[..., Any], tuple, dict] | None:
        with self._lock:
            while self._pending:
                task = self._pending.popleft()
                if task[0].set_running_or_notify_cancel():
                    return task
            return None

    def _dispatch(self) -> None:
        try:
            while True:
                with self._lock:
                    while len(self._slots) < min(self._n, len(self._pending) + self._busy()):
                        self._slots.append(_Slot(self._ctx))  # a dead worker's replacement
                    slots = list(self._slots)
                for slot in slots:  # idle workers take the next tasks
                    if slot.future is None and (task := self._next_task()) is not None:
                        self._send(slot, task)
                with self._lock:
                    closing, terminate, idle = self._closing, self._terminate, not self._pending
                if terminate or (closing and idle and not self._busy()):
                    return
                ready = wait([self._wake_r, *(s.conn for s in slots), *(s.process.sentinel for s in slots)])
                if self._wake_r in ready:
                    while self._wake_r.poll():
                        self._wake_r.recv()
                    with self._lock:  # after the drain: a submit from now on sends a new wake-up
                        self._woken = False
                for slot in slots:
                    if (slot.conn in ready or slot.process.sentinel in ready) and not self._service(slot):
                        with self._lock:
                            self._slots.remove(slot)
        finally:
            with self._lock:
                slots, self._slots = self._slots, []
            for slot in slots:
                if slot.future is None:
                    with contextlib.suppress(OSError):
                        slot.conn.send(None)
                else:
                    slot.process.terminate()
            for slot in slots:
                slot.process.join()
                slot.conn.close()
                if slot.future is not None:  # terminated by shutdown(cancel_futures=True)
                    slot.future.set_exception(RuntimeError("terminated: the pool was shut down"))

    def _busy(self) -> int:
        return sum(s.future is not None for s in self._slots)

    def _send(self, slot: _Slot, task: tuple[Future[Any], Callable[..., Any], tuple, dict]) -> None:
        fut, fn, args, kwargs = task
        slot.future = fut
        try:
            slot.conn.send((fn, args, kwargs))
        except Exception as exc:  # an unpicklable task fails alone; a dead worker is buried next
            if not isinstance(exc, OSError):
                slot.future = None
                fut.set_exception(exc)

    def _service(self, slot: _Slot) -> bool:
        """Take ``slot``'s reply, or bury its worker if it has died; False when it is gone."""
        try:
            if slot.conn.poll():
                ok, value = slot.conn.recv()
                fut, slot.future = slot.future, None
                if fut is not None:
                    fut.set_result(value) if ok else fut.set_exception(value)
                return True
        except (EOFError, OSError):
            pass  # the worker's end is closed: it has died
        else:
            if slot.process.is_alive():
                return True
        self._bury(slot)
        return False

    def _bury(self, slot: _Slot) -> None:
        slot.process.join()
        fut, slot.future = slot.future, None
        if fut is not None:
            died = WorkerDied(slot.process.exitcode)
            self.deaths.append(str(died))
            fut.set_exception(died)
        slot.conn.close()
