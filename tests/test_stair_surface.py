"""The kinematic world's beams on a real surface (issue 12): texture and overhang change what the
GP2D12s read, the ideal surface reads as before."""

from __future__ import annotations

from ipd.core.stair_geometry import StairParams
from ipd.core.stair_surface import SurfaceSpec
from ipd.hardware.sim import SimulatedRobot
from ipd.hardware.sim.noise import SimNoise


def _front_in(surface: SurfaceSpec | None, offset: float) -> float:
    robot = SimulatedRobot(
        StairParams(7.0, 11.0, 4, 0.0),
        "ascend",
        noise=SimNoise.none(),
        start_offset_in=offset,
        surface=surface,
    )
    frame = robot.read(0.0)
    assert frame.ir_front_in is not None
    return frame.ir_front_in


def test_world_beams_see_the_surface():
    ideal = _front_in(None, 30.0)
    assert _front_in(SurfaceSpec(), 30.0) == ideal  # all-zero spec: exactly the old beams
    rough = [_front_in(SurfaceSpec(texture_rms_in=0.05, texture_seed=s), 30.0) for s in range(6)]
    assert len(set(rough)) > 1 and all(abs(r - ideal) < 0.5 for r in rough)  # texture, within inches
    # The same place on the same surface reads the same: the texture is fixed to it.
    assert _front_in(SurfaceSpec(texture_rms_in=0.05, texture_seed=2), 30.0) == rough[2]
