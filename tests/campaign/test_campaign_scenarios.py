"""Scenario drawing, success rule, failure classes and the summary of ``ipd.lab.campaign`` (in process)."""

from __future__ import annotations

import argparse
import io
import json
import shlex
from concurrent.futures import ThreadPoolExecutor

import pytest

from ipd.cli import sim as sim_cli
from ipd.lab import campaign
from ipd.lab.campaign import (
    Scenario,
    draw_scenario,
    failure_class,
    is_false_success,
    is_success,
    run_seed,
    summarize,
)

DRAWS = [draw_scenario(7, i) for i in range(400)]


def test_run_seed_is_a_function_of_campaign_seed_and_index():
    assert run_seed(1, 5) == run_seed(1, 5)
    seeds = {run_seed(1, i) for i in range(1000)}
    assert len(seeds) == 1000
    assert run_seed(1, 5) != run_seed(2, 5)
    assert all(0 <= s < 2**32 for s in seeds)


def test_same_seed_and_index_draw_the_same_scenario():
    assert draw_scenario(7, 3) == DRAWS[3]
    assert draw_scenario(8, 3) != DRAWS[3]


@pytest.mark.parametrize("s", DRAWS[:: 400 // 40], ids=lambda s: f"run{s.index}")
def test_scenario_within_the_issue_ranges(s: Scenario):
    assert s.direction in ("ascend", "descend")
    assert campaign.RISE_IN[0] <= s.rise_in <= campaign.RISE_IN[1]
    assert campaign.RUN_IN[0] <= s.run_in <= campaign.RUN_IN[1]
    assert campaign.STEPS[0] <= s.steps <= campaign.STEPS[1]
    assert 0.0 <= s.heading_deg < 360.0 + 1e-9
    assert campaign.START_OFFSET_IN[0] <= s.start_offset_in <= campaign.START_OFFSET_IN[1]
    off = (s.start_heading_deg - s.heading_deg + 180.0) % 360.0 - 180.0
    assert abs(off) <= campaign.START_HEADING_OFF_DEG + 0.11  # both rounded to 0.1 deg


def test_draws_cover_the_ranges():
    assert {s.direction for s in DRAWS} == {"ascend", "descend"}
    steps = {s.steps for s in DRAWS}
    assert min(steps) == campaign.STEPS[0] and max(steps) == campaign.STEPS[1]
    assert min(s.heading_deg for s in DRAWS) < 30 and max(s.heading_deg for s in DRAWS) > 330
    offs = [abs((s.start_heading_deg - s.heading_deg + 180.0) % 360.0 - 180.0) for s in DRAWS]
    assert max(offs) > 100


def _slips(s: Scenario, kind: str) -> list[tuple[int, float]]:
    out = []
    for spec in s.slips:
        k, at, amount = spec.split(":")
        if k == kind:
            out.append((int(at), float(amount)))
    return out


def test_slip_rate_zero_and_one():
    assert all(not draw_scenario(3, i, slip_rate=0.0).slips for i in range(100))
    every = [draw_scenario(3, i, slip_rate=1.0) for i in range(100)]
    assert all(len(_slips(s, "yaw")) == 1 and len(_slips(s, "back")) == 1 for s in every)


def test_slip_rate_is_the_stated_rate():
    n = 400
    yaw = sum(bool(_slips(s, "yaw")) for s in DRAWS)
    back = sum(bool(_slips(s, "back")) for s in DRAWS)
    expect, sd = n * campaign.DEFAULT_SLIP_RATE, (n * 0.25 * 0.75) ** 0.5
    assert abs(yaw - expect) < 4 * sd and abs(back - expect) < 4 * sd


def test_slips_stay_on_the_flight_and_within_range():
    for i in range(300):
        s = draw_scenario(11, i, slip_rate=1.0)
        ((at, deg),) = _slips(s, "yaw")
        assert 1 <= at <= s.steps
        assert campaign.YAW_SLIP_DEG[0] - 0.05 <= abs(deg) <= campaign.YAW_SLIP_DEG[1] + 0.05
        ((at, n),) = _slips(s, "back")
        assert n == int(n) and campaign.BACK_SLIP_STEPS[0] <= n <= campaign.BACK_SLIP_STEPS[1]
        if s.direction == "ascend":  # slides back from nosing `at`: stays at or above nosing 1
            assert 2 <= at <= s.steps and n <= at - 1
        else:  # slides forward from nosing `at`: stays at or before the last nosing
            assert 1 <= at <= s.steps - 1 and at + n <= s.steps


def _sim_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    sim_cli.add_arguments(parser)
    return parser


@pytest.mark.parametrize("i", [0, 1, 2, 5, 17])
def test_command_is_ipd_sim_with_the_scenario_values(i: int):
    s = draw_scenario(5, i, slip_rate=0.6, controller="thesis" if i == 17 else "predictive")
    argv = shlex.split(s.command())
    assert argv[:2] == ["ipd", "sim"]
    a = _sim_parser().parse_args(argv[2:])
    assert (a.direction, a.rise, a.run, a.steps, a.heading) == (
        s.direction,
        s.rise_in,
        s.run_in,
        s.steps,
        s.heading_deg,
    )
    assert (a.seed, a.start_offset, a.start_heading) == (s.seed, s.start_offset_in, s.start_heading_deg)
    assert tuple(a.slip) == s.slips and a.controller == s.controller and a.json
    assert [sim_cli.parse_slip(x) for x in a.slip] == s.disturbances()
    # the counter is always named (the profile's default may change; old lines keep their meaning)
    assert a.counter == s.counter
    # the kinematic world's surface: the same texture, overhang and rounding, the texture on --seed
    assert (a.world, a.texture, a.overhang, a.nosing_radius) == (
        "kinematic",
        s.texture_in,
        s.overhang_in,
        s.nosing_radius_in,
    )
    assert sim_cli.surface(a) == s.surface()


def test_surface_draws_cover_their_ranges_and_leave_the_base_scenario_alone():
    tex = [s.texture_in for s in DRAWS]
    over = [s.overhang_in for s in DRAWS]
    assert 0.0 <= min(tex) < 0.005 and 0.045 < max(tex) <= campaign.TEXTURE_RMS_IN[1]
    assert 0.0 <= min(over) < 0.05 and 1.2 < max(over) <= campaign.OVERHANG_IN[1]
    rounded = sum(s.nosing_radius_in > 0 for s in DRAWS)
    assert abs(rounded - 200) < 4 * 10  # half the flights, 4 sd of a binomial(400, 0.5)
    for i in (0, 3, 9):
        ideal = draw_scenario(7, i, surface=False)
        assert ideal.surface() is None and (ideal.texture_in, ideal.overhang_in) == (0.0, 0.0)
        assert ideal.command().count("--texture") == 0
        surface = ("texture_in", "overhang_in", "nosing_radius_in")
        base = {k: v for k, v in vars_of(ideal).items() if k not in surface}
        assert base == {k: v for k, v in vars_of(DRAWS[i]).items() if k in base}
        physics = draw_scenario(7, i, world="physics")
        assert physics.texture_in == 0.0 and physics.overhang_in == DRAWS[i].overhang_in
        assert "--texture" not in physics.command() and "--friction" in physics.command()


def vars_of(s: Scenario) -> dict:
    from dataclasses import asdict

    return asdict(s)


OK = {"result": "SUCCESS", "steps": 5, "steps_counted": 5, "steps_true": 5, "hazards": [], "reason": ""}


def test_success_needs_result_exact_count_and_no_hazard():
    assert is_success(OK) and failure_class(OK) == ""
    wrong = {**OK, "steps_counted": 4}
    assert not is_success(wrong) and failure_class(wrong) == "count error"
    lost = {**OK, "steps_true": 6, "steps_counted": 6}
    assert not is_success(lost)
    hazard = {**OK, "hazards": [{"kind": "nose_drop", "t": 1.0, "detail": "x"}]}
    assert not is_success(hazard) and failure_class(hazard) == "hazard: nose_drop"
    failed = {**OK, "result": "FAILURE", "reason": "skew +27.3 deg", "stage_name": "A2.3 drive"}
    assert failure_class(failed) == "failure: skew # deg (stage A2.3 drive)"
    other = {**failed, "reason": "skew -31.0 deg"}
    assert failure_class(other) == failure_class(failed)  # grouped by reason, numbers aside


def test_a_false_success_is_success_said_with_a_wrong_count_or_off_the_flight_end():
    up = {**OK, "direction": "ascend", "on_landing": True, "on_floor": False}
    down = {**OK, "direction": "descend", "on_landing": False, "on_floor": True}
    assert not is_false_success(up) and not is_false_success(down)
    assert is_false_success({**up, "steps_counted": 4})  # the controller's count is wrong
    assert is_false_success({**up, "steps_true": 4, "steps_counted": 5})  # it counted nosings not climbed
    assert is_false_success({**up, "on_landing": False})  # said done short of the landing
    assert is_false_success({**down, "on_floor": False})
    hazard = {**up, "hazards": [{"kind": "riser_strike", "t": 1.0, "detail": ""}]}
    assert not is_false_success(hazard) and not is_success(hazard)  # a hazard is its own failure
    assert not is_false_success({**up, "result": "FAILURE", "steps_counted": 4})  # an honest failure


def _record(run: int, ok: bool, **kw) -> dict:
    summary = {**OK, "direction": "ascend", "protocol": 1, "final_heading_error_deg": -2.0, **kw}
    if not ok:
        summary.setdefault("steps_counted", 4)
    summary.setdefault("on_landing", summary["direction"] == "ascend")
    summary.setdefault("on_floor", summary["direction"] == "descend")
    return {
        "run": run,
        "seed": 100 + run,
        "success": is_success(summary),
        "failure_class": failure_class(summary),
        "scenario": {"direction": summary["direction"], "slips": []},
        "reproduce": f"ipd sim ascend --seed {100 + run}",
        **summary,
    }


def test_summary_counts_rates_and_failures():
    recs = [
        _record(0, True),
        _record(1, False, steps_counted=6, protocol=2),
        _record(2, True, direction="descend", final_heading_error_deg=4.0),
        _record(3, False, hazards=[{"kind": "tip_over_risk", "t": 2.0, "detail": ""}], direction="descend"),
    ]
    s = summarize(recs, {"seed": 1})
    assert (s["runs"], s["successes"], s["success_rate"]) == (4, 2, 0.5)
    assert s["by_protocol"]["1"] == {"runs": 3, "successes": 2, "success_rate": round(2 / 3, 4)}
    assert s["by_direction"]["descend"]["successes"] == 1
    assert s["count_errors"] == {"runs": 1, "by_error": {"+1": 1}}
    assert s["hazards_by_kind"] == {"tip_over_risk": 1}
    assert s["final_heading_error_deg"]["all"]["max"] == 4.0
    assert s["final_heading_error_deg"]["all"]["mean"] == pytest.approx(2.5)
    assert {f["run"] for f in s["failures"]} == {1, 3}
    assert all(f["reproduce"].startswith("ipd sim ") and f["seed"] for f in s["failures"])
    assert sum(c["count"] for c in s["failure_classes"].values()) == 2
    assert s["false_successes"] == {"runs": 1, "list": [1]}  # SUCCESS said with 6 counted of 5 (3: a hazard)
    json.dumps(s)  # serialisable


def test_a_crashing_run_is_an_error_record_not_a_crash(monkeypatch):
    import ipd.service.simulate

    def boom(*a, **k):
        raise RuntimeError("world fell over")

    monkeypatch.setattr(ipd.service.simulate, "run_behavior", boom)
    rec = campaign.run_one(draw_scenario(1, 0))
    assert rec["result"] == "ERROR" and not rec["success"]
    assert rec["failure_class"].startswith("error: RuntimeError")
    s = summarize([rec], {})
    assert s["errors"] == 1 and s["successes"] == 0


def test_run_campaign_writes_one_flushed_line_per_run(monkeypatch):
    import ipd.service.simulate

    monkeypatch.setattr(ipd.service.simulate, "run_behavior", lambda d, p, **k: {**OK, "steps": p.steps})
    scenarios = [draw_scenario(2, i) for i in range(5)]
    out = io.StringIO()
    seen = []
    with ThreadPoolExecutor(2) as pool:
        recs = campaign.run_campaign(scenarios, pool, out, seen.append)
    lines = out.getvalue().splitlines()
    assert len(lines) == 5 == len(seen)
    assert [r["run"] for r in recs] == list(range(5))
    assert sorted(json.loads(x)["run"] for x in lines) == list(range(5))


def test_the_steps_range_changes_the_step_count_only():
    """Issue 12 draws 2-60 steps, issue 8 drew 2-20 (``ipd campaign --steps 2-20``): a run seed gives
    the same base scenario with either; only the step count and the slips' nosings differ."""
    moved = {"steps", "slips"}
    for i in range(200):
        wide, narrow = draw_scenario(7, i, slip_rate=0.5), draw_scenario(7, i, 0.5, steps_range=(2, 20))
        assert 2 <= narrow.steps <= 20 and 2 <= wide.steps <= 60
        a, b = vars_of(wide), vars_of(narrow)
        assert {k: v for k, v in a.items() if k not in moved} == {
            k: v for k, v in b.items() if k not in moved
        }
        assert [s.split(":")[0] for s in wide.slips] == [s.split(":")[0] for s in narrow.slips]
    assert max(draw_scenario(7, i, steps_range=(2, 20)).steps for i in range(400)) == 20


@pytest.mark.parametrize(("text", "want"), [("2-60", (2, 60)), ("2-20", (2, 20)), (" 5 - 5 ", (5, 5))])
def test_steps_option_parses_lo_hi(text, want):
    from ipd.cli.campaign import steps_range

    assert steps_range(text) == want


@pytest.mark.parametrize("text", ["60-2", "0-5", "2-201", "2", "a-b", "2.5-6"])
def test_steps_option_refuses_bad_ranges(text):
    from ipd.cli.campaign import steps_range

    with pytest.raises(argparse.ArgumentTypeError):
        steps_range(text)
