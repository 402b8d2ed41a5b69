"""A side view of a simulated climb, animated: the flight's profile and the robot's true pose.

Works for either world (``SimulatedRobot`` or ``PhysicsRobot``): each frame is the body polyline at
the track contact line (rear flipper tip, rear axle, front axle, front flipper tip), the deck outline
where the world has one, and the front IR beam, all in the stair frame (inches). Ground truth drawn
for people, never read by the controller. ``SideViewRecorder`` is a ``run_behavior`` observer;
``write_animation`` writes a GIF (Pillow) or an MP4 (ffmpeg, where installed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

Polyline = list[tuple[float, float]]


def stair_outline(robot: Any) -> Polyline:
    """The profile the robot is on: the physics world's own (overhang drawn), else the kinematic
    world's ``Staircase`` (sharp nosings), floor to landing."""
    flight = getattr(robot, "flight", None)
    if flight is not None:
        return flight.outline()
    st = robot.stair
    pts = [(st.x0_in - 40.0, 0.0)]
    for k in range(1, st.steps + 1):
        x, _ = st.nosing(k)
        pts += [(x, (k - 1) * st.rise_in), (x, k * st.rise_in)]
    pts.append((st.landing_x_in + 80.0, st.landing_z_in))
    return pts


@dataclass
class SideFrame:
    t: float
    body: Polyline
    deck: Polyline | None
    beam: tuple[float, float, float, float] | None
    label: str


@dataclass
class SideViewRecorder:
    """Samples the robot every ``every_s`` seconds of simulated time (an observer of ``SimTick``s,
    or call ``sample(robot, t)`` yourself)."""

    every_s: float = 0.5
    frames: list[SideFrame] = field(default_factory=list)
    outline: Polyline | None = None
    _next_t: float = 0.0

    def __call__(self, tick: Any) -> None:
        self.sample(tick.robot, tick.t, getattr(tick, "stage_name", ""))

    def sample(self, robot: Any, t: float, label: str = "") -> None:
        if t + 1e-9 < self._next_t:
            return
        self._next_t = t + self.every_s
        if self.outline is None:
            self.outline = stair_outline(robot)
        deck = robot.chassis_outline() if hasattr(robot, "chassis_outline") else None
        beams = robot.ir_beams()
        self.frames.append(SideFrame(t, list(robot.pose_points()), deck, beams[0] if beams else None, label))


def write_animation(rec: SideViewRecorder, path: str, fps: float = 10.0, title: str = "") -> int:
    """Write the frames to ``path`` (.gif or .mp4); returns the number of frames written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    if not rec.frames or rec.outline is None:
        raise ValueError("nothing recorded")
    xs = [p[0] for p in rec.outline] + [p[0] for f in rec.frames for p in f.body]
    zs = [p[1] for p in rec.outline] + [p[1] for f in rec.frames for p in f.body]
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=64)
    ax.set_aspect("equal")
    ax.set_xlim(min(xs) - 5, max(xs) + 5)
    ax.set_ylim(min(zs) - 5, max(zs) + 20)
    ax.set_xlabel("x along the flight (in)")
    ax.set_ylabel("z (in)")
    ox, oz = zip(*rec.outline, strict=True)
    ax.fill_between(ox, oz, min(zs) - 5, color="#c8bfa8", step=None)
    ax.plot(ox, oz, color="#7a6f55", lw=1.5)
    (body,) = ax.plot([], [], "-o", color="#223", lw=3, ms=4)
    (deck,) = ax.plot([], [], "-", color="#576b45", lw=2)
    (beam,) = ax.plot([], [], "--", color="#c33", lw=1)
    text = ax.text(0.01, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    if title:
        ax.set_title(title, fontsize=10)

    def draw(i: int):
        f = rec.frames[i]
        bx, bz = zip(*f.body, strict=True)
        body.set_data(bx, bz)
        if f.deck:
            dx, dz = zip(*([*f.deck, f.deck[0]]), strict=True)
            deck.set_data(dx, dz)
        if f.beam:
            x, z, ux, uz = f.beam
            beam.set_data([x, x + 12 * ux], [z, z + 12 * uz])
        text.set_text(f"t = {f.t:5.1f} s  {f.label}")
        return body, deck, beam, text

    anim = animation.FuncAnimation(fig, draw, frames=len(rec.frames), blit=False)
    if path.endswith(".mp4"):
        writer: Any = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    anim.save(path, writer=writer)
    plt.close(fig)
    return len(rec.frames)


def write_still(rec: SideViewRecorder, path: str, every: int = 4, title: str = "") -> None:
    """One PNG with every ``every``-th recorded pose overlaid (the climb at a glance)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not rec.frames or rec.outline is None:
        raise ValueError("nothing recorded")
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=100)
    ax.set_aspect("equal")
    ox, oz = zip(*rec.outline, strict=True)
    ax.fill_between(ox, oz, min(oz) - 5, color="#c8bfa8")
    ax.plot(ox, oz, color="#7a6f55", lw=1.5)
    n = len(rec.frames[::every])
    for k, f in enumerate(rec.frames[::every]):
        c = plt.cm.viridis(k / max(1, n - 1))
        bx, bz = zip(*f.body, strict=True)
        ax.plot(bx, bz, "-o", color=c, lw=2, ms=3)
        if f.deck:
            dx, dz = zip(*([*f.deck, f.deck[0]]), strict=True)
            ax.plot(dx, dz, "-", color=c, lw=1)
    ax.set_xlabel("x along the flight (in)")
    ax.set_ylabel("z (in)")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
