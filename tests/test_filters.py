from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ipd.core.calibration import dwt_angle_deg, dwt_volts, gp2d12_adc, gp2d12_distance_in
from ipd.core.filters import FirstDifference, HeadingMedian, MedianFilter
from ipd.core.profile import DWTCalibration, GP2D12Calibration


def run(f, xs):
    return [f.update(x) for x in xs]


def test_median3_matches_thesis_fig_2_9_style_example():
    # raw 1, 5, 2, 8, 3: windows (1,5,2)->2, (5,2,8)->5, (2,8,3)->3
    assert run(MedianFilter(3), [1, 5, 2, 8, 3]) == [None, None, 2, 5, 3]


def test_median_removes_single_sample_spike():
    out = run(MedianFilter(3), [10, 10, 200, 10, 10])
    assert max(v for v in out if v is not None) == 10


@given(st.lists(st.floats(-1e6, 1e6), min_size=5, max_size=30), st.integers(1, 7))
def test_median_equals_sorted_middle(xs, n):
    f = MedianFilter(n)
    for i, x in enumerate(xs):
        got = f.update(x)
        if i + 1 >= n:
            assert got == sorted(xs[i + 1 - n : i + 1])[(n - 1) // 2]


def test_first_difference():
    assert run(FirstDifference(), [3, 5, 4]) == [None, 2, -1]


def test_heading_median_across_north():
    out = run(HeadingMedian(3), [359.0, 1.0, 0.0, 2.0])
    assert out[2] == pytest.approx(0.0) and out[3] == pytest.approx(1.0)


def test_gp2d12_calibration_hand_worked():
    cal = GP2D12Calibration()
    # 496.6 * 100^-0.9 = 496.6 / 63.0957 = 7.870
    assert gp2d12_distance_in(100, cal) == pytest.approx(7.870, abs=1e-3)
    assert gp2d12_adc(gp2d12_distance_in(57, cal), cal) == pytest.approx(57)


def test_dwt_eq_2_1_hand_worked():
    cal = DWTCalibration(v_low=1.0, v_high=4.0)
    assert dwt_angle_deg(1.0, cal) == pytest.approx(-65.0)
    assert dwt_angle_deg(4.0, cal) == pytest.approx(85.0)
    assert dwt_angle_deg(2.3, cal) == pytest.approx(0.0)  # 150 * 1.3 / 3 - 65
    assert dwt_volts(20.0, cal) == pytest.approx(2.7)
