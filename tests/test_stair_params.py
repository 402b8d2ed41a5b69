"""One check of stair parameters for every entry point: the CLI's --stairs, ipd send, the console,
Set Behavior and the tree (``StairParams.problem`` / ``StairParams.checked``)."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import pytest

from ipd.core.stair_geometry import RISE_IN, RUN_IN, STEPS, InvalidStairs, StairParams


def ipd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "ipd", *args], capture_output=True, text=True, timeout=120)


def test_a_building_stair_is_a_flight_and_its_heading_is_normalised():
    p = StairParams.checked(7, 11, 12, 370.0)
    assert p == StairParams(7.0, 11.0, 12, 10.0) and p.problem(whole_inches=True) is None
    assert StairParams.checked(7.5, 11.25, 3, -90.0).heading_deg == 270.0  # the simulator takes fractions


@pytest.mark.parametrize(
    ("numbers", "why"),
    [
        ((math.nan, 11, 12, 0.0), "finite"),
        ((7, math.inf, 12, 0.0), "finite"),
        ((7, 11, math.nan, 0.0), "finite"),
        ((RISE_IN[0] - 0.5, 11, 12, 0.0), "out of range"),
        ((RISE_IN[1] + 1, 11, 12, 0.0), "out of range"),
        ((7, RUN_IN[1] + 1, 12, 0.0), "out of range"),
        ((7, 11, STEPS[0] - 1, 0.0), "out of range"),
        ((7, 11, STEPS[1] + 1, 0.0), "out of range"),
        ((7, 11, 99999999999, 0.0), "out of range"),
        ((7, 11, 3.5, 0.0), "whole number"),
        ((7, 11, 12, math.nan), "heading"),
        ((7, 11, 12, -math.inf), "heading"),
        ((7, 11, True, 0.0), "numbers"),
        (("7", 11, 12, 0.0), "numbers"),
    ],
)
def test_numbers_that_describe_no_flight_are_refused_with_the_reason(numbers, why):
    with pytest.raises(InvalidStairs, match=why):
        StairParams.checked(*numbers)
    assert why in StairParams(*numbers).problem()


def test_set_behavior_carries_whole_inches():
    assert StairParams.checked(7.5, 11, 3, 0.0).rise_in == 7.5
    with pytest.raises(InvalidStairs, match=re.escape("rise 7.5 in: Set Behavior carries whole inches")):
        StairParams.checked(7.5, 11, 3, 0.0, whole_inches=True)
    with pytest.raises(InvalidStairs, match=re.escape("run 11.2 in")):
        StairParams.checked(7, 11.2, 3, 0.0, whole_inches=True)


def test_the_limits_are_inclusive():
    assert StairParams.checked(RISE_IN[0], RUN_IN[0], STEPS[0], 0.0, whole_inches=True)
    assert StairParams.checked(RISE_IN[1], RUN_IN[1], STEPS[1], 0.0, whole_inches=True)


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("sim", "ascend", "--rise", "nan", "--run", "11", "--steps", "3", "--heading", "0"), "finite"),
        (("sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "inf"), "heading"),
        (("dot", "--behavior", "ascend", "--stairs", "7,11,3,nan"), "heading"),
        (("dot", "--behavior", "ascend", "--stairs", "70,11,3,0"), "out of range"),
        (("dot", "--behavior", "ascend", "--stairs", "7,11,3.5,0"), "whole number"),
        (("run", "--stairs", "7,11,12,nan"), "heading"),
        (("ocu", "--stairs", "7.5,11,12,0"), "whole inches"),
        (
            (
                "send",
                "--timeout",
                "0.1",
                "set-behavior",
                "1",
                "--rise",
                "7",
                "--run",
                "11",
                "--steps",
                "99999999999",
                "--heading",
                "0",
            ),
            "out of range",
        ),
        (
            (
                "send",
                "--timeout",
                "0.1",
                "set-behavior",
                "1",
                "--rise",
                "7",
                "--run",
                "11",
                "--steps",
                "3",
                "--heading",
                "nan",
            ),
            "heading",
        ),
    ],
    ids=[
        "sim-nan",
        "sim-heading",
        "dot-heading",
        "dot-range",
        "dot-steps",
        "run",
        "ocu",
        "send-steps",
        "send-nan",
    ],
)
def test_every_verb_refuses_bad_stairs_in_one_line_with_exit_2(args, says):
    done = ipd(*args)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert (
        says in done.stderr and len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    )
