"""The fuzzy set tables of thesis 3.2.3 (src/ipd/core/fuzzy.py)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ipd.core.fuzzy import (
    SkewVerdict,
    TrackSet,
    align_turn_pct,
    heading_error_deg,
    skew_verdict,
    track_set,
)


@pytest.mark.parametrize(
    ("error", "pct"),
    [(120.0, 100.0), (91.0, 100.0), (75.0, 75.0), (61.0, 75.0), (40.0, 50.0), (25.0, 50.0), (10.0, 25.0)],
)
def test_align_turn_speed_table(error, pct):
    assert align_turn_pct(error) == pct
    assert align_turn_pct(-error) == -pct


def test_align_is_done_within_four_degrees():
    assert align_turn_pct(3.9) == 0.0
    assert align_turn_pct(-4.0) == 0.0
    assert align_turn_pct(4.1) == 25.0


def test_heading_error_takes_the_shortest_way_round():
    assert heading_error_deg(10.0, 350.0) == pytest.approx(20.0)  # clockwise through north
    assert heading_error_deg(350.0, 10.0) == pytest.approx(-20.0)
    assert heading_error_deg(90.0, 0.0) == pytest.approx(90.0)
    assert heading_error_deg(0.0, 200.0) == pytest.approx(160.0)  # |diff| > 180 reverses


@given(st.floats(0, 360), st.floats(0, 360))
def test_heading_error_is_bounded_and_consistent(target, current):
    e = heading_error_deg(target, current)
    assert -180.0 <= e < 180.0
    assert (current + e - target) % 360.0 == pytest.approx(0.0, abs=1e-6) or abs(
        (current + e - target) % 360.0 - 360.0
    ) < 1e-6


@pytest.mark.parametrize(
    ("error", "verdict", "pct"),
    [
        (3.0, SkewVerdict.HOLD, 0.0),
        (5.5, SkewVerdict.HOLD, 0.0),  # inside the 6 deg tolerance
        (7.0, SkewVerdict.CORRECT, 15.0),
        (-7.0, SkewVerdict.CORRECT, -15.0),
        (12.0, SkewVerdict.CORRECT, 25.0),
        (24.9, SkewVerdict.CORRECT, 25.0),
        (25.1, SkewVerdict.STOP, 0.0),
        (-40.0, SkewVerdict.STOP, 0.0),
    ],
)
def test_skew_bands(error, verdict, pct):
    assert skew_verdict(error) == (verdict, pct)


def test_flipper_three_sets():
    assert track_set(10.0, 20.0) is TrackSet.BELOW
    assert track_set(19.1, 20.0) is TrackSet.AROUND
    assert track_set(21.0, 20.0) is TrackSet.AROUND
    assert track_set(21.2, 20.0) is TrackSet.ABOVE
