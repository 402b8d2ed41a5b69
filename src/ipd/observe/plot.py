"""A trace on one time axis (``ipd plot``), like thesis fig. 4-3 and the figures after it.

Panels, top to bottom: both IR readings with the counted steps; their second differences with the
thesis threshold (-0.2, thesis 4.1.2) and the counted steps; heading against the stair heading;
flipper angles commanded (the running flipper move's target) and measured (DWTs); the wrench
commands (and flipper rates); the lifecycle state and protocol stage timeline. Matplotlib on the
non-interactive Agg backend, so it runs headless.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

from ipd.core.profile import ANDROS, PlatformProfile

_NAN = math.nan


def _num(v: Any) -> float:
    return _NAN if v is None else float(v)


class TraceSeries:
    """The columns of a trace's tick lines that the plot draws (None becomes NaN)."""

    def __init__(self, lines: Sequence[dict[str, Any]]) -> None:
        self.t: list[float] = []
        self.cols: dict[str, list[float]] = {
            k: []
            for k in (
                "ir_front_in",
                "ir_rear_in",
                "d2_front",
                "d2_rear",
                "heading_deg",
                "stair_heading_deg",
                "track_front_deg",
                "track_rear_deg",
                "target_front_deg",
                "target_rear_deg",
                "linear_x_pct",
                "rotational_z_pct",
                "front_track_pct",
                "rear_track_pct",
            )
        }
        self.steps: list[tuple[float, int, int]] = []  # (t, event, count)
        self.states: list[str] = []
        self.stages: list[str] = []
        for line in lines:
            self._add(line)

    def _add(self, line: dict[str, Any]) -> None:
        t = float(line["t"])
        p = line.get("percepts") or {}
        cmd = line.get("command") or {}
        params = line.get("params") or {}
        c = self.cols
        self.t.append(t)
        for key in ("ir_front_in", "ir_rear_in", "d2_front", "d2_rear", "heading_deg"):
            c[key].append(_num(p.get(key)))
        c["track_front_deg"].append(_num(p.get("track_front_deg")))
        c["track_rear_deg"].append(_num(p.get("track_rear_deg")))
        c["stair_heading_deg"].append(_num(params.get("parameter_5")))
        targets = {"front": _NAN, "rear": _NAN}
        for row in line.get("tree") or ():
            if row.get("status") == "RUNNING" and row.get("target_deg") is not None:
                targets[row.get("track", "front")] = float(row["target_deg"])
        c["target_front_deg"].append(targets["front"])
        c["target_rear_deg"].append(targets["rear"])
        for key in ("linear_x_pct", "rotational_z_pct", "front_track_pct", "rear_track_pct"):
            c[key].append(_num(cmd.get(key)))
        if p.get("step_event"):
            self.steps.append((t, int(p["step_event"]), int(p.get("step_count", 0))))
        self.states.append(str(line.get("state", "")))
        stage = line.get("stage_name") or ""
        # The bar is narrow: a protocol stage shows its tag ("A2.3"), the opening its first word.
        self.stages.append(stage.split()[0] if stage and line.get("behaviour") else "")


def unwrap_deg(values: Sequence[float], reference: Sequence[float]) -> list[float]:
    """Compass headings drawn without the 0/360 jump: each within 180 deg of its reference (the
    stair heading of the tick, else the heading drawn before it), so a climb heading 0 deg shows
    as small swings about 0, not a band between 0 and 360."""
    out: list[float] = []
    for value, ref in zip(values, reference, strict=True):
        if value != value:  # NaN: no heading this tick
            out.append(value)
            continue
        near = ref if ref == ref else next((v for v in reversed(out) if v == v), value)
        out.append(near + (value - near + 180.0) % 360.0 - 180.0)
    return out


def _robust_ylim(ax: Any, values: Sequence[float]) -> None:
    """Keep a single spike (a GP2D12 glitch, thesis 2.3.1) from flattening the rest of the panel."""
    finite = sorted(v for v in values if v == v)
    if len(finite) > 20:
        lo, hi = finite[len(finite) // 200], finite[-1 - len(finite) // 200]
        pad = 0.1 * (hi - lo) or 1.0
        ax.set_ylim(lo - pad, hi + pad)


def _segments(t: Sequence[float], labels: Sequence[str], dt: float) -> list[tuple[float, float, str]]:
    """Runs of equal labels as (start, width, label)."""
    out: list[tuple[float, float, str]] = []
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            out.append((t[start], t[i - 1] - t[start] + dt, labels[start]))
            start = i
    return out


def plot_trace(
    lines: Sequence[dict[str, Any]],
    output: str | os.PathLike[str],
    *,
    profile: PlatformProfile = ANDROS,
    title: str | None = None,
    dpi: int = 90,
    fmt: str | None = None,
) -> None:
    """Draw the tick ``lines`` of a trace into ``output``, exactly that file, as ``fmt`` (png, svg or
    pdf; None: matplotlib's choice by suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = TraceSeries(lines)
    c, t = s.cols, s.t
    fig, axes = plt.subplots(
        6, 1, sharex=True, figsize=(11, 12), gridspec_kw={"height_ratios": [1.2, 1.2, 1, 1.2, 1, 0.8]}
    )
    ir, d2, hd, fl, wr, tl = axes
    step_t = [x[0] for x in s.steps]

    ir.plot(t, c["ir_front_in"], lw=0.8, label="IR front")
    ir.plot(t, c["ir_rear_in"], lw=0.8, label="IR rear")
    ir.set_ylabel("IR distance (in)")
    _robust_ylim(ir, c["ir_front_in"] + c["ir_rear_in"])
    for when, event, count in s.steps:
        ir.axvline(when, color="green" if event > 0 else "red", lw=0.6, alpha=0.6)
        ir.annotate(
            str(count), (when, 1.0), xycoords=("data", "axes fraction"), fontsize=7, ha="center", va="top"
        )

    d2.plot(t, c["d2_front"], lw=0.8, label="d2 front")
    d2.plot(t, c["d2_rear"], lw=0.8, label="d2 rear")
    threshold = profile.stair_counter.threshold
    d2.axhline(threshold, color="k", ls="--", lw=0.8, label=f"threshold {threshold:g}")
    for when in step_t:
        d2.axvline(when, color="green", lw=0.6, alpha=0.4)
    d2.set_ylabel("second difference")

    hd.plot(t, unwrap_deg(c["heading_deg"], c["stair_heading_deg"]), lw=0.8, label="heading (median)")
    hd.plot(t, c["stair_heading_deg"], lw=1.2, ls="--", color="k", label="stair heading")
    hd.set_ylabel("heading (deg)")

    fl.plot(t, c["track_front_deg"], lw=0.9, label="front measured")
    fl.plot(t, c["track_rear_deg"], lw=0.9, label="rear measured")
    fl.plot(t, c["target_front_deg"], lw=1.4, ls="--", color="C0", label="front commanded")
    fl.plot(t, c["target_rear_deg"], lw=1.4, ls="--", color="C1", label="rear commanded")
    fl.set_ylabel("flipper angle (deg)")

    wr.plot(t, c["linear_x_pct"], lw=0.9, label="linear X")
    wr.plot(t, c["rotational_z_pct"], lw=0.9, label="rotational Z")
    wr.plot(t, c["front_track_pct"], lw=0.7, ls=":", label="front flipper rate")
    wr.plot(t, c["rear_track_pct"], lw=0.7, ls=":", label="rear flipper rate")
    wr.set_ylabel("command (%)")

    dt = profile.tick_s
    for row, labels in ((1, s.states), (0, s.stages)):
        for i, (x, w, label) in enumerate(_segments(t, labels, dt) if t else ()):
            if not label:
                continue
            tl.broken_barh([(x, w)], (row - 0.4, 0.8), color=f"C{i % 10}", alpha=0.5)
            tl.text(x + w / 2, row, label, ha="center", va="center", fontsize=6, rotation=0, clip_on=True)
    tl.set_yticks([0, 1], ["stage", "state"])
    tl.set_ylim(-0.6, 1.6)
    tl.set_xlabel("time (s)")

    for ax in axes[:-1]:
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7, ncol=4, framealpha=0.6)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(output, dpi=dpi, format=fmt)
    plt.close(fig)
