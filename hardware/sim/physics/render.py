"""Pictures of the physics world with MuJoCo's own offscreen renderer (EGL here: Mesa's llvmpipe).

``MujocoVideo`` is an observer like ``ipd.observe.side_view.SideViewRecorder``: called with a tick
(anything with ``.robot`` and ``.t``) it renders the robot every ``every_s`` of simulated time from the
side of the flight, following the chassis; ``write`` makes a GIF (Pillow) or an MP4 (ffmpeg). The side
walls are drawn translucent so the robot shows through. ``available()`` says whether a GL context
can be had on this machine (``MUJOCO_GL`` defaults to ``egl`` for a headless run).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from typing import Any

WALL_ALPHA = 0.2


def _gl() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


def available() -> bool:
    """True when MuJoCo can open an offscreen context here."""
    _gl()
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        with mujoco.Renderer(m, 8, 8):
            pass
    except Exception:
        return False
    return True


class MujocoVideo:
    """Frames of a ``PhysicsRobot`` from the side of the flight (the -y side, azimuth 90 deg)."""

    def __init__(self, every_s: float = 0.5, width: int = 480, height: int = 270, distance_m: float = 3.2):
        _gl()
        self.every_s = every_s
        self.size = (width, height)
        self.distance_m = distance_m
        self.frames: list[Any] = []
        self._next_t = 0.0
        self._renderer: Any = None
        self._cam: Any = None

    def __call__(self, tick: Any) -> None:
        self.sample(tick.robot, tick.t)

    def sample(self, robot: Any, t: float) -> None:
        if t + 1e-9 < self._next_t:
            return
        self._next_t = t + self.every_s
        import mujoco

        if self._renderer is None:
            m = robot.m
            for g in range(m.ngeom):
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
                if name.startswith("wall_"):
                    m.geom_rgba[g][3] = WALL_ALPHA
            self._renderer = mujoco.Renderer(m, self.size[1], self.size[0])
            self._cam = mujoco.MjvCamera()
            self._cam.distance, self._cam.azimuth, self._cam.elevation = self.distance_m, 90.0, -15.0
        self._cam.lookat[:] = robot.d.qpos[:3]
        self._renderer.update_scene(robot.d, self._cam)
        self.frames.append(self._renderer.render().copy())

    def write(self, path: str, fps: float = 10.0) -> int:
        """Write the frames to ``path`` (.gif or .mp4); returns their number."""
        from PIL import Image

        if not self.frames:
            raise ValueError("nothing recorded")
        images = [Image.fromarray(f) for f in self.frames]
        if path.endswith(".mp4"):
            ffmpeg = shutil.which("ffmpeg")
            if ffmpeg is None:
                raise ValueError("an .mp4 needs ffmpeg on PATH (a .gif does not)")
            with tempfile.TemporaryDirectory() as tmp:
                for i, im in enumerate(images):
                    im.save(os.path.join(tmp, f"f{i:05d}.png"))
                subprocess.run(
                    [ffmpeg, "-y", "-loglevel", "error", "-framerate", str(fps), "-i",
                     os.path.join(tmp, "f%05d.png"), "-pix_fmt", "yuv420p", path],
                    check=True,
                )  # fmt: skip
        else:
            small = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for im in images]
            small[0].save(path, save_all=True, append_images=small[1:], duration=round(1000 / fps), loop=0)
        return len(images)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
