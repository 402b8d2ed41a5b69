"""Hand-worked checks of the shared stair geometry and calibrations."""

from __future__ import annotations

import math

import pytest

from ipd.core.calibration import dwt_angle_deg, dwt_volts, gp2d12_adc, gp2d12_distance_in
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import Staircase, StairParams, choose_protocol


def test_length_and_pitch_of_a_7_by_11_flight():
    p = StairParams(7.0, 11.0, 12)
    assert p.pitch_deg == pytest.approx(32.47, abs=0.01)  # atan(7/11)
    assert p.length_in == pytest.approx(12 * 13.0384, abs=1e-3)


def test_arbiter_at_below_and_above_critical_length():
    crit = ANDROS.critical_length_in
    step = StairParams(7.0, 11.0, 1).step_length_in
    below = StairParams(7.0, 11.0, int(crit // step))
    above = StairParams(7.0, 11.0, int(crit // step) + 1)
    assert below.length_in < crit < above.length_in
    assert choose_protocol(below, ANDROS) == 1
    assert choose_protocol(above, ANDROS) == 2
    exact = StairParams(crit / 2, 0.0, 2)  # L == critical exactly (a vertical "flight" of two rises)
    assert exact.length_in == pytest.approx(crit)
    assert choose_protocol(exact, ANDROS) == 1


def test_raycast_down_onto_floor_tread_and_riser():
    s = Staircase(7.0, 11.0, 3, x0_in=10.0)
    assert s.raycast(0.0, 4.0, 0.0, -1.0, 40.0) == pytest.approx(4.0)  # floor
    assert s.raycast(15.0, 11.0, 0.0, -1.0, 40.0) == pytest.approx(4.0)  # tread 1 at z=7
    assert s.raycast(40.0, 25.0, 0.0, -1.0, 40.0) == pytest.approx(4.0)  # landing at z=21
    # Horizontal ray towards riser 1 from x=4: hits x=10 after 6 in.
    assert s.raycast(4.0, 3.0, 1.0, 0.0, 40.0) == pytest.approx(6.0)
    # A ray perpendicular to a 7/11 stair line from above a nosing hits that nosing.
    b = math.atan2(7, 11)
    nx, nz = s.nosing(2)
    h = 4.0
    px, pz = nx - h * math.sin(b), nz + h * math.cos(b)
    assert s.raycast(px, pz, math.sin(b), -math.cos(b), 40.0) == pytest.approx(h, abs=1e-9)
    assert s.raycast(0.0, 4.0, 0.0, 1.0, 40.0) == math.inf


def test_gp2d12_and_dwt_calibrations_invert():
    cal = ANDROS.gp2d12
    assert gp2d12_distance_in(100, cal) == pytest.approx(496.6 * 100**-0.9)
    assert gp2d12_distance_in(gp2d12_adc(6.5, cal), cal) == pytest.approx(6.5)
    dwt = ANDROS.dwt_front
    assert dwt_angle_deg(dwt.v_low, dwt) == pytest.approx(-65.0)
    assert dwt_angle_deg(dwt.v_high, dwt) == pytest.approx(85.0)
    assert dwt_angle_deg(dwt_volts(12.5, dwt), dwt) == pytest.approx(12.5)
