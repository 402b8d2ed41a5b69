"""The Foxglove layout of docs/foxglove_layout.json, and an honest picture of it.

:func:`layout` builds the layout (Foxglove's layout JSON: ``configById`` panels arranged by a
``layout`` mosaic) from the channel definitions of :mod:`ipd.observe.foxglove_channels`, so a panel
can only name a field a channel has (a test checks every path). The panels follow thesis fig. 4-3:
IR ranges with the counted steps; second differences with the threshold (thesis 4.1.2) and the
counted steps; heading against the stair heading; flipper angles and rates; the state and stage
timeline; beside them the 3D side view (staircase and robot), the events (Log panel) and the tree.

:func:`render` draws the same panels with matplotlib from an exported MCAP file, read with the mcap
reader: a picture of what the layout shows, for the README, where Foxglove itself cannot be run. It
is labelled as such on the picture; it is not a Foxglove screenshot.

``python -m ipd.observe.foxglove_layout`` prints the layout; ``... --render CLIMB.mcap OUT.png``
draws the picture.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

from ipd.observe.foxglove_channels import COMMAND, LIFECYCLE, LOG, PERCEPTS, ROBOT, STAIRS, TREE, Channel

# panel id -> (title, [(channel, field, label)])
PLOTS: dict[str, tuple[str, list[tuple[Channel, str, str]]]] = {
    "Plot!ir": (
        "IR range (in) and counted steps",
        [
            (PERCEPTS, "ir_front_in", "front IR"),
            (PERCEPTS, "ir_rear_in", "rear IR"),
            (PERCEPTS, "step_count", "steps counted"),
        ],
    ),
    "Plot!d2": (
        "second differences, threshold, counted steps",
        [
            (PERCEPTS, "d2_front", "d2 front"),
            (PERCEPTS, "d2_rear", "d2 rear"),
            (PERCEPTS, "d2_threshold", "threshold (thesis 4.1.2)"),
            (PERCEPTS, "step_event", "step event"),
        ],
    ),
    "Plot!heading": (
        "heading (deg)",
        [(PERCEPTS, "heading_deg", "heading"), (PERCEPTS, "stair_heading_deg", "stair heading")],
    ),
    "Plot!flippers": (
        "flippers: angle (deg, DWT) and rate command (%)",
        [
            (PERCEPTS, "track_front_deg", "front angle"),
            (PERCEPTS, "track_rear_deg", "rear angle"),
            (COMMAND, "front_track_pct", "front rate %"),
            (COMMAND, "rear_track_pct", "rear rate %"),
        ],
    ),
}
TIMELINE: tuple[str, list[tuple[Channel, str, str]]] = (
    "state and stage",
    [(LIFECYCLE, "state", "state"), (LIFECYCLE, "stage_name", "stage")],
)


def _path(channel: Channel, name: str) -> str:
    return f"{channel.topic}.{name}"


def panel_paths() -> list[tuple[Channel, str]]:
    """Every (channel, field) a panel of the layout names."""
    out = [(c, f) for _, series in PLOTS.values() for c, f, _ in series]
    return out + [(c, f) for c, f, _ in TIMELINE[1]]


def layout() -> dict[str, Any]:
    """The layout as Foxglove imports it (Layouts, "Import from file")."""
    config: dict[str, Any] = {}
    for panel, (title, series) in PLOTS.items():
        config[panel] = {
            "title": title,
            "paths": [
                {"value": _path(c, f), "label": label, "enabled": True, "timestampMethod": "receiveTime"}
                for c, f, label in series
            ],
            "showXAxisLabels": True,
            "showYAxisLabels": True,
            "showLegend": True,
            "legendDisplay": "floating",
            "showPlotValuesInLegend": False,
            "isSynced": True,
            "xAxisVal": "timestamp",
            "sidebarDimension": 240,
        }
    config["StateTransitions!stage"] = {
        "title": TIMELINE[0],
        "paths": [
            {"value": _path(c, f), "label": label, "timestampMethod": "receiveTime"}
            for c, f, label in TIMELINE[1]
        ],
        "isSynced": True,
    }
    config["3D!scene"] = {
        "followTf": "stairs",  # the frame of every scene entity: x along the flight, z up, metres
        "followMode": "follow-none",
        "cameraState": {
            "perspective": False,  # a side view, as the thesis draws the climb
            "distance": 4.0,
            "phi": 90.0,
            "thetaOffset": 0.0,
            "targetOffset": [0.6, 0.0, 0.4],
            "target": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.01,
            "far": 100,
        },
        "scene": {},
        "transforms": {},
        "topics": {STAIRS.topic: {"visible": True}, ROBOT.topic: {"visible": True}},
        "layers": {"grid": {"layerId": "foxglove.Grid", "visible": True, "frameLocked": True, "size": 4}},
    }
    config["RosOut!log"] = {"searchTerms": [], "minLogLevel": 1, "topicToRender": LOG.topic}
    config["RawMessages!tree"] = {
        "topicPath": f"{TREE.topic}.rows",
        "diffEnabled": False,
        "diffMethod": "custom",
        "diffTopicPath": "",
        "showFullMessageForDiff": False,
    }
    plots = ["Plot!ir", "Plot!d2", "Plot!heading", "Plot!flippers", "StateTransitions!stage"]

    def column(ids: list[str]) -> Any:
        if len(ids) == 1:
            return ids[0]
        return {
            "first": ids[0],
            "second": column(ids[1:]),
            "direction": "column",
            "splitPercentage": 100 / len(ids),
        }

    right = {
        "first": "3D!scene",
        "second": {"first": "RosOut!log", "second": "RawMessages!tree", "direction": "column"},
        "direction": "column",
        "splitPercentage": 50,
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": {"speed": 1},
        "layout": {"first": column(plots), "second": right, "direction": "row", "splitPercentage": 62},
    }


def layout_json() -> str:
    return json.dumps(layout(), indent=2) + "\n"


# ------------------------------------------------------------------------------------------ picture
def _series(path: str) -> dict[str, tuple[list[float], list[Any]]]:
    """topic.field -> (times in s, values) of every panel path, read from an exported MCAP file."""
    from mcap.reader import make_reader

    wanted: dict[str, list[str]] = {}
    for c, f in panel_paths():
        wanted.setdefault(c.topic, []).append(f)
    out: dict[str, tuple[list[float], list[Any]]] = {}
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=list(wanted)):
            data = json.loads(message.data)
            for f in wanted[channel.topic]:
                ts, vs = out.setdefault(f"{channel.topic}.{f}", ([], []))
                ts.append(message.log_time / 1e9)
                vs.append(data.get(f))
    return out


def _scene(path: str, times: list[float]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The staircase's cubes and the robot entity nearest each of ``times``."""
    from mcap.reader import make_reader

    stairs: list[dict[str, Any]] = []
    robots: list[tuple[float, dict[str, Any]]] = []
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=[STAIRS.topic, ROBOT.topic]):
            entity = json.loads(message.data)["entities"][0]
            if channel.topic == STAIRS.topic:
                stairs = entity["cubes"]
            else:
                robots.append((message.log_time / 1e9, entity))
    picked = [min(robots, key=lambda r, t=t: abs(r[0] - t))[1] for t in times] if robots else []
    return stairs, picked


def _log_lines(path: str, limit: int) -> list[str]:
    from mcap.reader import make_reader

    lines = []
    with open(path, "rb") as stream:
        for _, _, message in make_reader(stream).iter_messages(topics=[LOG.topic]):
            data = json.loads(message.data)
            lines.append(f"{message.log_time / 1e9:7.2f}  {data['message'][:70]}")
    return lines[:limit]


def render(mcap_path: str, png_path: str, dpi: int = 80) -> None:
    """The layout's panels drawn with matplotlib from ``mcap_path`` (labelled: not Foxglove)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    data = _series(mcap_path)
    fig = plt.figure(figsize=(15, 11))
    grid = fig.add_gridspec(5, 2, width_ratios=[1.6, 1], hspace=0.45, wspace=0.15)
    axes = [fig.add_subplot(grid[i, 0]) for i in range(5)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    for ax, (_, (title, series)) in zip(axes, PLOTS.items(), strict=False):
        for c, f, label in series:
            ts, vs = data.get(_path(c, f), ([], []))
            ax.plot(ts, [math.nan if v is None else v for v in vs], lw=1, label=label)
        values = sorted(v for c, f, _ in series for v in data.get(_path(c, f), ([], []))[1] if v is not None)
        if len(values) > 100:  # a lone reading far out of range (a GP2D12 miss) would flatten the rest
            lo, hi = values[len(values) // 100], values[-len(values) // 100 - 1]
            pad = 0.1 * (hi - lo) or 1.0
            ax.set_ylim(lo - pad, hi + pad)
            title += " [y: 1st-99th percentile]"
        ax.set_title(f"Plot: {title}", fontsize=9, loc="left")
        ax.legend(fontsize=7, loc="upper right")
        ax.grid(alpha=0.3)
    ax = axes[4]  # State Transitions panel: one row per path, a band per value
    for row, (c, f, _) in enumerate(TIMELINE[1]):
        ts, vs = data.get(_path(c, f), ([], []))
        start = 0
        for i in range(1, len(vs) + 1):
            if i == len(vs) or vs[i] != vs[start]:
                if vs[start]:
                    end = ts[i] if i < len(ts) else ts[-1]
                    ax.broken_barh(
                        [(ts[start], end - ts[start])], (row - 0.4, 0.8), alpha=0.5, color=f"C{start % 10}"
                    )
                    ax.text(ts[start], row, str(vs[start]).split()[0], fontsize=6, va="center")
                start = i
    ax.set_yticks(range(len(TIMELINE[1])), [label for _, _, label in TIMELINE[1]], fontsize=8)
    ax.set_title(f"State Transitions: {TIMELINE[0]}", fontsize=9, loc="left")
    ax.set_xlabel("time (s), the MCAP messages' log time = the tick's time")

    scene = fig.add_subplot(grid[0:2, 1])
    end = max((ts[-1] for ts, _ in data.values() if ts), default=0.0)
    stairs, robots = _scene(mcap_path, [end * k / 5 for k in range(6)])
    for cube in stairs:
        p, s = cube["pose"]["position"], cube["size"]
        scene.add_patch(
            plt.Rectangle((p["x"] - s["x"] / 2, p["z"] - s["z"] / 2), s["x"], s["z"], color="#b8ab8f")
        )
    for k, robot in enumerate(robots):
        cube = robot["cubes"][0]
        p, s, q = cube["pose"]["position"], cube["size"], cube["pose"]["orientation"]
        # the chassis axis in the x-z plane: q = (0, sin(-th/2), 0, cos(-th/2)) facing +x, and
        # (sin(th/2), 0, cos(th/2), 0) facing -x (foxglove_channels._quat_pitch)
        if abs(q["w"]) + abs(q["y"]) >= abs(q["x"]) + abs(q["z"]):
            angle = -2 * math.atan2(q["y"], q["w"])
        else:
            angle = -2 * math.atan2(q["x"], q["z"])
        ux, uz = math.cos(angle), math.sin(angle)
        corners = [
            (
                p["x"] + a * ux * s["x"] / 2 - b * uz * s["z"] / 2,
                p["z"] + a * uz * s["x"] / 2 + b * ux * s["z"] / 2,
            )
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))
        ]
        shade = 0.25 + 0.6 * k / max(1, len(robots) - 1)
        scene.add_patch(Polygon(corners, closed=True, alpha=0.5, color=(0.2, shade * 0.8, 0.2)))
        for line in robot["lines"]:  # a line list: axle to tip, one side (the other is behind it)
            xs, zs = [pt["x"] for pt in line["points"][:2]], [pt["z"] for pt in line["points"][:2]]
            c = line["color"]
            scene.plot(xs, zs, color=(c["r"], c["g"], c["b"]), lw=2)
    scene.autoscale_view()
    scene.set_ylim(min(-0.1, scene.get_ylim()[0]), scene.get_ylim()[1] + 0.3)
    scene.set_aspect("equal")
    scene.set_title(
        "3D: /ipd/scene/stairs + /ipd/scene/robot (side view, 6 instants)", fontsize=9, loc="left"
    )
    scene.set_xlabel("x along the flight (m)")
    scene.set_ylabel("z (m)")
    log = fig.add_subplot(grid[2:5, 1])
    log.axis("off")
    log.set_title("Log: /ipd/log (first events)", fontsize=9, loc="left")
    log.text(0, 1, "\n".join(_log_lines(mcap_path, 40)), va="top", family="monospace", fontsize=7)
    fig.suptitle(
        "NOT a Foxglove screenshot: the panels of docs/foxglove_layout.json drawn with matplotlib "
        f"from {mcap_path.rsplit('/', 1)[-1]}, read with the mcap reader",
        fontsize=11,
    )
    fig.savefig(png_path, dpi=dpi)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args[:1] == ["--render"] and len(args) == 3:
        render(args[1], args[2])
        return 0
    if args:
        print("usage: python -m ipd.observe.foxglove_layout [--render CLIMB.mcap OUT.png]", file=sys.stderr)
        return 2
    sys.stdout.write(layout_json())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
