from __future__ import annotations

import math

import numpy as np
import pytest

from ipd.core.stair_geometry import Staircase
from ipd.hardware.sim.tracegen import TraceSpec, chassis_line, generate, random_spec


def test_seeded_and_deterministic():
    a, b = generate(TraceSpec(seed=4)), generate(TraceSpec(seed=4))
    assert np.array_equal(a.front_adc, b.front_adc) and a.events == b.events


def test_on_the_flight_chassis_rests_on_the_nosings():
    s = Staircase(7.0, 11.0, 10)
    z, th = chassis_line(s, 50.0, 40.0)
    assert math.degrees(th) == pytest.approx(math.degrees(math.atan2(7, 11)))
    # the line through nosing 1 at pitch beta
    x1, z1 = s.nosing(1)
    assert z == pytest.approx(z1 + math.tan(th) * (50.0 - x1))


def test_flight_distances_span_h_to_h_plus_pocket_depth():
    h, rise, run = 5.0, 7.0, 11.0
    tr = generate(TraceSpec(rise_in=rise, run_in=run, steps=12, mode="flight", sensor_height_in=h))
    pocket = rise * run / math.hypot(rise, run)
    assert min(tr.front_in) >= h - 1e-6 and min(tr.front_in) < h + 0.3
    assert max(tr.front_in) <= h + pocket + 1e-6 and max(tr.front_in) > h + pocket - 0.5


def test_ascent_counts_every_step_and_descent_sees_the_edge():
    up = generate(TraceSpec(mode="ascend", steps=5))
    assert up.count == 5 and all(e.delta == 1 for e in up.events)
    down = generate(TraceSpec(mode="descend", steps=5))
    assert down.count == 5 and down.end_of_world_t is not None


def test_slip_in_truth():
    tr = generate(TraceSpec(mode="flight", steps=12, slips=(1,), seed=1))
    assert [e.delta for e in tr.events].count(-1) == 1


def test_random_spec_stays_in_the_envelope():
    rng = np.random.default_rng(0)
    for _ in range(50):
        s = random_spec(rng)
        assert 6 <= s.rise_in <= 8.5 and 9 <= s.run_in <= 12 and 3 <= s.sensor_height_in <= 8
        assert 2 <= s.speed_in_s <= 8


def test_csv_round_trip(tmp_path):
    tr = generate(TraceSpec(steps=3))
    path = tmp_path / "t.csv"
    tr.write_csv(path)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("t,front_adc,rear_adc") and len(lines) == len(tr.t) + 1


def _beam_crossing_index(tr, n: int) -> int:
    """Sample index of the n-th true event."""
    t = tr.events[n - 1].t
    return int(np.searchsorted(tr.t, t))


def test_descent_is_level_at_the_edge_and_on_the_flight_before_the_next_nosing():
    for rise, run, h in ((6.0, 12.0, 3.0), (8.5, 9.0, 8.0), (7.0, 11.0, 5.0)):
        tr = generate(TraceSpec(rise_in=rise, run_in=run, sensor_height_in=h, mode="descend", steps=4))
        beta = math.degrees(math.atan2(rise, run))
        i_edge, i_next = _beam_crossing_index(tr, 1), _beam_crossing_index(tr, 2)
        assert abs(tr.pitch_deg[i_edge]) < 0.5  # the landing edge passes under a level chassis
        assert tr.pitch_deg[i_next] == pytest.approx(beta, abs=0.5)  # tipped before nosing N-1
        assert tr.front_in[i_edge + 3] - tr.front_in[i_edge - 3] > 0.8 * rise  # a jump, not a V
        assert abs(tr.pitch_deg[-1]) < 0.5  # level on the floor


def test_ascent_starts_level_and_pitches_up_on_the_flippers_before_nosing_one():
    tr = generate(TraceSpec(mode="ascend", steps=4))
    beta = math.degrees(math.atan2(7.0, 11.0))
    i1 = _beam_crossing_index(tr, 1)
    assert tr.pitch_deg[0] == 0.0
    assert 0.0 < tr.pitch_deg[i1] < beta  # lifted by the raised flippers, not yet on the stair line
    assert max(tr.pitch_deg) == pytest.approx(beta, abs=0.5)
    assert abs(tr.pitch_deg[-1]) < 0.5  # level on the landing


def test_surface_disturbances_keep_the_profile_and_add_texture():
    """Overhang, rounding and texture (issue 12): the landing and the floor are still seen, the
    texture is fixed to the surface (the same place reads the same) and has its RMS."""
    import math

    from ipd.core.stair_geometry import Staircase
    from ipd.core.stair_surface import StairSurface, SurfaceSpec

    st = Staircase(7.0, 11.0, 4, 0.0)
    ideal = StairSurface(st)
    rough = StairSurface(
        st, SurfaceSpec(texture_rms_in=0.05, texture_seed=3, overhang_in=1.25, nosing_radius_in=0.25)
    )
    down = (0.0, -1.0)
    for x in (-20.0, 5.5, 60.0, 200.0):  # floor, tread 1, the landing, far along the landing
        d0 = ideal.raycast(x, 40.0, *down, 60.0)
        d1 = rough.raycast(x, 40.0, *down, 60.0)
        assert math.isfinite(d1) and abs(d1 - d0) < 0.25
        assert rough.raycast(x, 40.0, *down, 60.0) == d1
    xs = [float(x) for x in np.linspace(-30.0, -10.0, 400)]
    tex = np.array([40.0 - rough.raycast(x, 40.0, *down, 60.0) for x in xs])
    assert 0.03 < float(np.sqrt(np.mean(tex**2))) < 0.07
    # The overhang: a vertical beam 0.5 in in front of riser 2 meets the nosing of tread 2, not tread 1.
    assert abs(rough.raycast(10.5, 40.0, *down, 60.0) - (40.0 - 14.0)) < 0.25
    assert abs(ideal.raycast(10.5, 40.0, *down, 60.0) - (40.0 - 7.0)) < 1e-9
