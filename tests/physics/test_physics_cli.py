"""``--world physics`` and ``--video`` on ``ipd sim``, as a subprocess; the campaign's world-B draws."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ipd.lab.campaign import FRICTION, OVERHANG_IN, draw_scenario

SIM = [sys.executable, "-m", "ipd", "sim"]
FLIGHT = ["--rise", "7", "--run", "11", "--steps", "2", "--heading", "90"]


def ipd(*args: str, timeout: float = 1200.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SIM, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--friction", "0.8"], "need --world physics"),  # --overhang shapes the kinematic beams too
        (["--world", "physics", "--texture", "0.02"], "no surface texture"),
        (["--world", "physics", "--overhang", "3"], "overhang"),
        (["--world", "physics", "--nosing-radius", "2"], "nosing-radius"),
        (["--world", "cartoon"], "invalid choice"),
        (["--video", "climb.avi"], "expected a .gif or .mp4"),
    ],
)
def test_bad_world_arguments_are_one_line_usage_errors(args, message):
    r = ipd("ascend", *FLIGHT, *args)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_ipd_sim_runs_the_controller_in_the_physics_world(tmp_path):
    r = ipd("descend", *FLIGHT, "--world", "physics", "--overhang", "0.75", "--max-time", "40", "--json")
    assert r.returncode in (0, 1), r.stderr
    summary = json.loads(r.stdout)
    assert summary["world"] == "physics"
    assert summary["direction"] == "descend" and summary["steps"] == 2
    for key in ("steps_true", "hazards", "on_landing", "on_floor", "left_stairs", "final_pitch_deg"):
        assert key in summary
    assert all(set(h) == {"kind", "t", "detail"} for h in summary["hazards"])


def test_ipd_sim_video_draws_the_kinematic_world_as_a_side_view(tmp_path):
    out = tmp_path / "climb.gif"
    r = ipd("ascend", *FLIGHT, "--video", str(out))
    assert r.returncode in (0, 1), r.stderr
    data = out.read_bytes()
    assert data[:6] in (b"GIF89a", b"GIF87a")
    assert len(data) > 10_000


def test_the_campaign_draws_world_b_options_after_the_base_scenario():
    a = draw_scenario(7, 3)
    b = draw_scenario(7, 3, world="physics")
    base = lambda s: (s.direction, s.rise_in, s.run_in, s.steps, s.heading_deg, s.start_offset_in, s.slips)  # noqa: E731
    assert base(a) == base(b)  # the same flight in both worlds: comparable runs
    assert b.world == "physics" and a.world == "kinematic"
    assert OVERHANG_IN[0] <= b.overhang_in <= OVERHANG_IN[1]
    assert FRICTION[0] <= b.friction <= FRICTION[1]
    cmd = b.command()
    assert "--world physics" in cmd and "--overhang" in cmd and "--friction" in cmd
    assert "--world" not in a.command()
    radii = {draw_scenario(7, i, world="physics").nosing_radius_in > 0 for i in range(40)}
    assert radii == {True, False}  # some flights have rounded nosings, some sharp
