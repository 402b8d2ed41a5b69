"""The Foxglove channels of a climb: one home for their topics, schemas and messages.

``ipd export TRACE -o climb.mcap`` (:mod:`ipd.observe.export`) and the live server of ``ipd run
--foxglove`` / ``ipd sim --foxglove`` (:mod:`ipd.observe.foxglove_live`) both turn a tick record (the
trace's tick line, docs/trace_format.md) into the same messages with :class:`ChannelMapper`, so a file
and a live connection show the same channels. Every message is JSON (``message_encoding`` ``json``,
schema encoding ``jsonschema``), stamped with the tick's controller time. The channels
(docs/foxglove.md):

========================  ======================  ================================================
topic                     schema                  what
========================  ======================  ================================================
``/ipd/sensors``          ``ipd.SensorFrame``     the raw frame: IR counts and inches, DWT volts,
                                                  flipper angles, compass, device ages, faults
``/ipd/percepts``         ``ipd.Percepts``        filtered ranges, second differences with the
                                                  thesis threshold (4.1.2), step count and event,
                                                  end of world, stale devices
``/ipd/command``          ``ipd.Command``         the wrench and flipper rates written, the
                                                  tele-op wrench held
``/ipd/lifecycle``        ``ipd.Lifecycle``       state, behaviour, protocol, stage, tree status,
                                                  controllers, counters, events of the tick
``/ipd/tree``             ``ipd.TreeSnapshot``    the tree's rows (status, feedback, node values),
                                                  on each tick the tree changed
``/ipd/jaus/in``, ``out`` ``ipd.JausDatagram``    each datagram: peer, framing, hex, decoded JSON
``/ipd/truth``            ``ipd.WorldTruth``      simulated runs: the world's pose, nosings
                                                  passed, hazards (never seen by the controller)
``/ipd/log``              ``foxglove.Log``        each event of the tick, for the Log panel
``/ipd/scene/stairs``     ``foxglove.SceneUpdate`` the staircase, once (the live server latches it)
``/ipd/scene/robot``      ``foxglove.SceneUpdate`` the robot's side view: chassis and flippers
``/ipd/trace``            ``ipd.TraceLine``       MCAP files only: each trace line verbatim, so
                                                  ``ipd replay`` and ``ipd plot`` read the file
========================  ======================  ================================================

The Foxglove schemas (``foxglove.Log``, ``foxglove.SceneUpdate``) are written here as JSON schemas
of the fields sent, with the field names and types of Foxglove's published message schemas
(docs.foxglove.dev, "Message schemas"); Foxglove picks a panel by the schema name.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import jaus_codec as jc
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.service.trace import TreeView
from jaus_codec.jsonform import to_json

IN_TO_M = 0.0254  # Foxglove's 3D panel is in metres; the profile and the stairs are in inches


# ------------------------------------------------------------------------------------------ schemas
def _obj(properties: dict[str, Any], title: str) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": properties}


_NUM = {"type": ["number", "null"]}
_INT = {"type": ["integer", "null"]}
_STR = {"type": ["string", "null"]}
_BOOL = {"type": ["boolean", "null"]}
_ANY = {}  # free-form JSON (an object of counters, a list of events)
_TIME = _obj({"sec": {"type": "integer"}, "nsec": {"type": "integer"}}, "foxglove.Time")
_VEC3 = _obj({k: {"type": "number"} for k in "xyz"}, "foxglove.Vector3")
_QUAT = _obj({k: {"type": "number"} for k in "xyzw"}, "foxglove.Quaternion")
_POSE = _obj({"position": _VEC3, "orientation": _QUAT}, "foxglove.Pose")
_COLOR = _obj({k: {"type": "number"} for k in "rgba"}, "foxglove.Color")
_CUBE = _obj({"pose": _POSE, "size": _VEC3, "color": _COLOR}, "foxglove.CubePrimitive")
_LINE = _obj(
    {
        "type": {"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
        "pose": _POSE,
        "thickness": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": _VEC3},
        "color": _COLOR,
        "colors": {"type": "array", "items": _COLOR},
        "indices": {"type": "array", "items": {"type": "integer"}},
    },
    "foxglove.LinePrimitive",
)
_TEXT = _obj(
    {
        "pose": _POSE,
        "billboard": {"type": "boolean"},
        "font_size": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "color": _COLOR,
        "text": {"type": "string"},
    },
    "foxglove.TextPrimitive",
)
_ENTITY = _obj(
    {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": _obj({"sec": {"type": "integer"}, "nsec": {"type": "integer"}}, "foxglove.Duration"),
        "frame_locked": {"type": "boolean"},
        "metadata": {
            "type": "array",
            "items": _obj({"key": {"type": "string"}, "value": {"type": "string"}}, "foxglove.KeyValuePair"),
        },
        "cubes": {"type": "array", "items": _CUBE},
        "lines": {"type": "array", "items": _LINE},
        "texts": {"type": "array", "items": _TEXT},
    },
    "foxglove.SceneEntity",
)
SCENE_UPDATE_SCHEMA = _obj(
    {
        "deletions": {
            "type": "array",
            "items": _obj(
                {"timestamp": _TIME, "type": {"type": "integer"}, "id": {"type": "string"}},
                "foxglove.SceneEntityDeletion",
            ),
        },
        "entities": {"type": "array", "items": _ENTITY},
    },
    "foxglove.SceneUpdate",
)
LOG_SCHEMA = _obj(
    {
        "timestamp": _TIME,
        "level": {
            "type": "integer",
            "description": "0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL",
        },
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer"},
    },
    "foxglove.Log",
)

_FRAME = {
    "t": _NUM, "ir_front_adc": _INT, "ir_rear_adc": _INT, "ir_front_in": _NUM, "ir_rear_in": _NUM,
    "dwt_front_v": _NUM, "dwt_rear_v": _NUM, "track_front_deg": _NUM, "track_rear_deg": _NUM,
    "heading_deg": _NUM, "pitch_deg": _NUM, "roll_deg": _NUM, "ir_age_s": _NUM, "dwt_age_s": _NUM,
    "compass_age_s": _NUM, "faults": {"type": "array", "items": {"type": "string"}},
}  # fmt: skip
_PERCEPTS = {
    "t": _NUM, "heading_deg": _NUM, "pitch_deg": _NUM, "track_front_deg": _NUM, "track_rear_deg": _NUM,
    "ir_front_in": _NUM, "ir_rear_in": _NUM, "d2_front": _NUM, "d2_rear": _NUM, "d2_threshold": _NUM,
    "step_count": _INT, "step_event": _INT, "end_of_world": _BOOL, "stale": _ANY,
    "stair_heading_deg": _NUM,
}  # fmt: skip
_WRENCH = {k: _NUM for k in ("linear_x_pct", "rotational_z_pct", "front_track_pct", "rear_track_pct")}
_LIFECYCLE = {
    "tick": _INT, "state": _STR, "status_code": _INT, "behaviour": _STR, "params": _ANY, "protocol": _INT,
    "stage": _INT, "stage_name": _STR, "stage_index": _NUM, "tree_status": _STR, "controllers": _ANY,
    "last_result": _ANY, "counters": _ANY, "events": _ANY,
}  # fmt: skip
_ROW = {
    "id": _INT,
    "name": _STR,
    "type": _STR,
    "parent": _INT,
    "status": _STR,
    "feedback": _STR,
    "stage": _INT,
}
_DATAGRAM = {
    "t": _NUM, "direction": _STR, "peer": _STR, "framing": _STR, "hex": _STR, "message": _STR,
    "decoded": _ANY, "error": _STR,
}  # fmt: skip
_TRUTH = {
    "t": _NUM, "x_in": _NUM, "z_in": _NUM, "pitch_deg": _NUM, "heading_deg": _NUM,
    "front_flipper_deg": _NUM, "rear_flipper_deg": _NUM, "nosings_passed": _INT,
    "ir_nosings_passed": _INT, "on_landing": _BOOL, "on_floor": _BOOL, "left_stairs": _BOOL,
    "skew_deg": _NUM, "distance_travelled_in": _NUM, "front_axle_x_in": _NUM, "rear_axle_x_in": _NUM,
    "hazards": {"type": "array", "items": _obj({"kind": _STR, "t": _NUM, "detail": _STR}, "ipd.Hazard")},
}  # fmt: skip


@dataclass(frozen=True)
class Channel:
    """One Foxglove channel: its topic, schema name and JSON schema."""

    topic: str
    schema_name: str
    schema: dict[str, Any]
    live: bool = True  # sent by the live server too (``/ipd/trace`` is for files)

    @property
    def schema_bytes(self) -> bytes:
        return json.dumps(self.schema, separators=(",", ":")).encode()


SENSORS = Channel("/ipd/sensors", "ipd.SensorFrame", _obj(_FRAME, "ipd.SensorFrame"))
PERCEPTS = Channel("/ipd/percepts", "ipd.Percepts", _obj(_PERCEPTS, "ipd.Percepts"))
COMMAND = Channel(
    "/ipd/command",
    "ipd.Command",
    _obj({"t": _NUM, **_WRENCH, "teleop": _obj(_WRENCH, "ipd.Wrench")}, "ipd.Command"),
)
LIFECYCLE = Channel("/ipd/lifecycle", "ipd.Lifecycle", _obj(_LIFECYCLE, "ipd.Lifecycle"))
TREE = Channel(
    "/ipd/tree",
    "ipd.TreeSnapshot",
    _obj(
        {"tick": _INT, "behaviour": _STR, "rows": {"type": "array", "items": _obj(_ROW, "ipd.TreeRow")}},
        "ipd.TreeSnapshot",
    ),
)
JAUS_IN = Channel("/ipd/jaus/in", "ipd.JausDatagram", _obj(_DATAGRAM, "ipd.JausDatagram"))
JAUS_OUT = Channel("/ipd/jaus/out", "ipd.JausDatagram", _obj(_DATAGRAM, "ipd.JausDatagram"))
TRUTH = Channel("/ipd/truth", "ipd.WorldTruth", _obj(_TRUTH, "ipd.WorldTruth"))
LOG = Channel("/ipd/log", "foxglove.Log", LOG_SCHEMA)
STAIRS = Channel("/ipd/scene/stairs", "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)  # once (latched live)
ROBOT = Channel("/ipd/scene/robot", "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)
TRACE = Channel(
    "/ipd/trace",
    "ipd.TraceLine",
    _obj({"version": _INT, "kind": _STR}, "ipd.TraceLine (docs/trace_format.md, verbatim)"),
    live=False,
)
CHANNELS: tuple[Channel, ...] = (
    SENSORS, PERCEPTS, COMMAND, LIFECYCLE, TREE, JAUS_IN, JAUS_OUT, TRUTH, LOG, STAIRS, ROBOT, TRACE,
)  # fmt: skip
BY_TOPIC = {c.topic: c for c in CHANNELS}

_LOG_LEVEL = {"refused": 3, "dropped": 3, "preempted": 3, "failure": 4}  # else INFO (2), as the service logs


# ------------------------------------------------------------------------------------------ helpers
def stamp(t: float) -> dict[str, int]:
    """A controller time in seconds as a Foxglove ``Time``."""
    ns = time_ns(t)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def time_ns(t: float) -> int:
    """A controller time in seconds as the integer nanoseconds MCAP and Foxglove stamp with."""
    return max(0, round(t * 1e9))


def _quat_pitch(pitch_deg: float, facing: int) -> dict[str, float]:
    """The orientation of a body pitched ``pitch_deg`` nose up, facing +x (1) or -x (-1).

    Foxglove's frames are right-handed with z up: a nose-up pitch is a negative rotation about +y;
    facing -x adds a half turn about z first (q = q_yaw * q_pitch)."""
    half = math.radians(-pitch_deg) / 2.0
    qy, qw = math.sin(half), math.cos(half)
    if facing >= 0:
        return {"x": 0.0, "y": qy, "z": 0.0, "w": qw}
    # (0, 0, 1, 0) * (0, qy, 0, qw) = (-qy, 0, qw, 0)
    return {"x": -qy, "y": 0.0, "z": qw, "w": 0.0}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _vec(x: float, y: float, z: float) -> dict[str, float]:
    """A point in metres, to 0.1 mm (display only: far below what a 3D view shows of a robot)."""
    return {"x": round(x, 4), "y": round(y, 4), "z": round(z, 4)}


def _rgba(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


def decode_datagram(item: dict[str, Any], direction: str) -> dict[str, Any]:
    """A recorded datagram (``inbound``/``outbound`` item of a tick line) with its JAUS message decoded;
    a datagram the codec refuses keeps its hex and says why (as the controller counts it)."""
    out: dict[str, Any] = {"direction": direction, **item}
    try:
        header, message = jc.decode(bytes.fromhex(item["hex"]))
        decoded = to_json(header, message)
        out["message"] = decoded.get("message")
        out["decoded"] = decoded
    except (jc.DecodeError, ValueError, KeyError, TypeError) as exc:
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


# ------------------------------------------------------------------------------------------- mapper
class ChannelMapper:
    """Tick records in, ``(channel, t, message)`` out: the one translation export and live share.

    ``header`` gives the run's stairs (for the scene) and profile; ``tick(line, truth)`` takes one
    tick record (a trace tick line, or the live record with ``tree_nodes`` on the tick a tree
    started) and the world's truth of that tick (a ``GroundTruth`` or its dict; None on a real
    robot). The tree is folded with :class:`~ipd.service.trace.TreeView`, as ``ipd dot`` and
    ``ipd plot`` fold it, and sent on the ticks it changed."""

    def __init__(self, header: dict[str, Any], profile: PlatformProfile = ANDROS) -> None:
        self.header = header
        self.profile = profile
        self.tree = TreeView()
        self._scene_sent = False
        self._tree_fresh = True  # the first tick sends the tree (empty when none runs), then on change
        self._tree_dirty = False
        stairs = header.get("stairs") or None
        self.stairs = stairs if isinstance(stairs, dict) else None
        self.facing = -1 if header.get("start") == "top" or header.get("behaviour") == "descend" else 1

    def start_tree(self, nodes: list[list[Any]], values: list[list[Any]] | None = None) -> None:
        """A trace's ``tree`` line (a repeat carries the values so far); its tick follows."""
        self.tree.start(nodes, values)
        self._tree_fresh = True

    def tick(
        self, line: dict[str, Any], truth: Any = None, wanted: set[str] | None = None
    ) -> Iterator[tuple[Channel, float, dict[str, Any]]]:
        """The messages of one tick record; with ``wanted`` (topics), only those are built (the tree
        is folded either way, so a channel subscribed later starts right)."""
        t = float(line["t"])
        if line.get("tree_nodes") is not None:  # the live record of the tick a tree started on
            self.start_tree(line["tree_nodes"])
        tree_changed = (
            self._tree_fresh or bool(line.get("tree_changes")) or line.get("tree") != self.tree.statuses
        )
        self._tree_fresh = False
        self.tree.tick(line)

        def want(channel: Channel) -> bool:
            return wanted is None or channel.topic in wanted

        frame = line.get("frame") or {}
        if want(SENSORS):
            yield SENSORS, t, frame
        if want(PERCEPTS):
            percepts = dict(line.get("percepts") or {})
            percepts["d2_threshold"] = self.profile.stair_counter.threshold
            params = line.get("params")
            percepts["stair_heading_deg"] = params.get("parameter_5") if isinstance(params, dict) else None
            yield PERCEPTS, t, percepts
        if want(COMMAND):
            yield COMMAND, t, {"t": t, **(line.get("command") or {}), "teleop": line.get("teleop") or {}}
        if want(LIFECYCLE):
            stage = line.get("stage")
            message = {k: line.get(k) for k in _LIFECYCLE}
            # a number for the Plot panel's stage timeline: protocol + stage / 10 (1.3 = A1.3), 0 idle
            message["stage_index"] = (line.get("protocol") or 0) + stage / 10.0 if stage else 0.0
            yield LIFECYCLE, t, message
        if want(TREE) and (tree_changed or self._tree_dirty):
            rows = self.tree.rows()
            self._tree_dirty = False
            yield TREE, t, {"tick": line.get("tick"), "behaviour": line.get("behaviour"), "rows": rows}
        elif tree_changed:
            self._tree_dirty = True  # not wanted this tick: sent the next tick it is
        if want(JAUS_IN):
            for item in line.get("inbound") or ():
                yield JAUS_IN, t, decode_datagram(item, "in")
        if want(JAUS_OUT):
            for item in line.get("outbound") or ():
                yield JAUS_OUT, t, {"t": t, **decode_datagram(item, "out")}
        if want(LOG):
            for event in line.get("events") or ():
                yield LOG, t, _log_message(t, event)
        truth_json = truth_to_json(truth) if truth is not None else None
        if truth_json is not None and want(TRUTH):
            yield TRUTH, t, truth_json
        if not self._scene_sent and self.stairs is not None and want(STAIRS):
            yield STAIRS, t, {"deletions": [], "entities": [self._staircase(t)]}
            self._scene_sent = True
        if want(ROBOT):
            yield ROBOT, t, {"deletions": [], "entities": [self._robot(t, frame, truth_json)]}

    # -- the 3D scene: the stair frame (x along the flight from riser 1, z up), side view ---------------
    def _staircase(self, t: float) -> dict[str, Any]:
        s = self.stairs or {}
        rise, run, steps = float(s.get("rise_in", 0)), float(s.get("run_in", 0)), int(s.get("steps", 0))
        width = 36.0  # display only: a flight's width does not enter the side view
        landing = 2 * self.profile.chassis_length_in  # room for the whole robot on the landing
        cubes = []
        for k in range(1, steps + 1):
            x0 = (k - 1) * run  # riser k (ipd.core.stair_geometry.Staircase, x0 = 0)
            depth = run if k < steps else landing
            cubes.append(
                {
                    "pose": {
                        "position": _vec((x0 + depth / 2) * IN_TO_M, 0.0, k * rise / 2 * IN_TO_M),
                        "orientation": _IDENTITY,
                    },
                    "size": _vec(depth * IN_TO_M, width * IN_TO_M, k * rise * IN_TO_M),
                    "color": _rgba(0.65, 0.6, 0.5, 1.0),
                }
            )
        return {
            "timestamp": stamp(t),
            "frame_id": "stairs",
            "id": "staircase",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True,
            "metadata": [{"key": "stairs", "value": json.dumps(s)}],
            "cubes": cubes,
            "lines": [],
            "texts": [],
        }

    def _robot(self, t: float, frame: dict[str, Any], truth: dict[str, Any] | None) -> dict[str, Any]:
        """The chassis as a cube on its main-track contact line, the flippers as lines from the axles:
        from the world's truth when there is one, else at the origin with the measured pitch and
        flipper angles (a real robot's position along the flight is not measured)."""
        p = self.profile
        if truth is not None:
            x, z, pitch = truth["x_in"], truth["z_in"], truth["pitch_deg"]
            phi_f, phi_r = truth["front_flipper_deg"], truth["rear_flipper_deg"]
        else:
            x, z = 0.0, 0.0
            pitch = frame.get("pitch_deg") or 0.0
            phi_f, phi_r = frame.get("track_front_deg") or 0.0, frame.get("track_rear_deg") or 0.0
        f = self.facing
        th = math.radians(pitch)
        # body axes in the stair's x-z plane: forward u (travel direction), up n
        ux, uz = f * math.cos(th), math.sin(th)
        nx, nz = -f * math.sin(th), math.cos(th)
        half, r = p.chassis_length_in / 2, p.track_radius_in

        y_half = 12.0 * IN_TO_M  # display only: the flippers drawn on both sides of the chassis

        def at(a: float, b: float, y: float) -> dict[str, float]:  # body (forward a, up b) -> metres
            return _vec((x + a * ux + b * nx) * IN_TO_M, y, (z + a * uz + b * nz) * IN_TO_M)

        def flipper(sign: int, phi: float, color: dict[str, float]) -> dict[str, Any]:
            """One flipper as a line list: axle to tip on each side (type 2, LINE_LIST)."""
            ph = math.radians(phi)
            axle = (sign * half, r)
            tip = (
                axle[0] + sign * p.flipper_length_in * math.cos(ph),
                r + p.flipper_length_in * math.sin(ph),
            )
            return {
                "type": 2,
                "pose": {"position": _vec(0.0, 0.0, 0.0), "orientation": _IDENTITY},
                "thickness": 2 * r * IN_TO_M,
                "scale_invariant": False,
                "points": [at(*end, y) for y in (-y_half, y_half) for end in (axle, tip)],
                "color": color,
                "colors": [],
                "indices": [],
            }

        centre = at(0.0, r, 0.0)
        lines = [flipper(1, phi_f, _rgba(0.9, 0.3, 0.1)), flipper(-1, phi_r, _rgba(0.1, 0.4, 0.9))]
        return {
            "timestamp": stamp(t),
            "frame_id": "stairs",
            "id": "robot",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True,
            "metadata": [{"key": "pose", "value": "truth" if truth is not None else "measured pitch"}],
            "cubes": [
                {
                    "pose": {"position": centre, "orientation": _quat_pitch(pitch, f)},
                    "size": _vec(p.chassis_length_in * IN_TO_M, 2 * y_half, 2 * r * IN_TO_M),
                    "color": _rgba(0.3, 0.35, 0.3, 0.9),
                }
            ],
            "lines": lines,
            "texts": [],
        }


def _log_message(t: float, event: dict[str, Any]) -> dict[str, Any]:
    """One event of a tick (docs/trace_format.md, Events) as a ``foxglove.Log``."""
    kind = str(event.get("event", ""))
    detail = {k: v for k, v in event.items() if k != "event"}
    return {
        "timestamp": stamp(t),
        "level": _LOG_LEVEL.get(kind, 2),
        "message": f"{kind} {json.dumps(detail, separators=(',', ':'))}",
        "name": "ipd",
        "file": "",
        "line": 0,
    }


def truth_to_json(truth: Any) -> dict[str, Any]:
    """A ``GroundTruth`` (``ipd.hardware.sim.world``) as JSON values, field by field."""
    if isinstance(truth, dict):
        return truth
    return {
        "t": truth.t,
        "x_in": truth.x_in,
        "z_in": truth.z_in,
        "pitch_deg": truth.pitch_deg,
        "heading_deg": truth.heading_deg,
        "front_flipper_deg": truth.front_flipper_deg,
        "rear_flipper_deg": truth.rear_flipper_deg,
        "nosings_passed": truth.nosings_passed,
        "ir_nosings_passed": truth.ir_nosings_passed,
        "on_landing": truth.on_landing,
        "on_floor": truth.on_floor,
        "left_stairs": truth.left_stairs,
        "skew_deg": truth.skew_deg,
        "distance_travelled_in": truth.distance_travelled_in,
        "front_axle_x_in": truth.front_axle_x_in,
        "rear_axle_x_in": truth.rear_axle_x_in,
        "hazards": [{"kind": h.kind, "t": h.t, "detail": h.detail} for h in truth.hazards],
    }


def encode(message: dict[str, Any]) -> bytes:
    """A message as JSON bytes (non-finite floats never reach here: the record has none)."""
    return json.dumps(message, separators=(",", ":")).encode()
