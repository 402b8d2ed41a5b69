"""What every IPD behaviour shares: its blackboard keys under a namespace, the tick's Percepts, the
command keys the runner merges into one ``ActuatorCommand``.

Command keys (relative to the namespace; the runner merges them after each tick, ``runner.py``):

* ``cmd/drive_pct``: propulsive linear X, written only by ``Drive`` (and zeroed by ``StopRobot``).
* ``cmd/turn_pct``: rotational Z of the opening sequence's ``AlignPlatform``.
* ``cmd/skew_turn_pct``: rotational Z of the skew alignment guard; it adds to ``cmd/turn_pct``.
* ``cmd/front_track_pct`` / ``cmd/rear_track_pct``: flipper rates, written by ``MoveFlipper``.
* ``cmd/stop``: a guard's stop; when True the runner outputs STOP whatever the other keys say.

Each behaviour declares what it reads and writes (``READS`` / ``WRITES``) and gets a blackboard client
with exactly that access when ``setup(namespace=...)`` runs (the runner calls it for the whole tree).
"""

from __future__ import annotations

import typing

import py_trees
import py_trees.logging as _pt_logging
from py_trees.blackboard import Blackboard
from py_trees.common import Access, Status

from ipd.core.profile import ANDROS, PlatformProfile

if typing.TYPE_CHECKING:  # the Percepts type lives in ipd.core.perception
    from ipd.core.perception import Percepts

DEFAULT_NAMESPACE = "ipd"

PERCEPTS = "percepts"
STAIR_HEADING = "stair/heading_deg"
STAIR_STEPS = "stair/steps"
STAIR_LENGTH = "stair/length_in"
STAIR_PITCH = "stair/pitch_deg"
STAIR_CRITICAL = "stair/critical_length_in"
STAIR_PROTOCOL = "stair/protocol"
COUNTER_STEPS = "counter/steps"
SKEW_ERROR = "guard/skew_error_deg"
SKEW_MAX = "guard/max_skew_deg"

CMD_DRIVE = "cmd/drive_pct"
CMD_TURN = "cmd/turn_pct"
CMD_SKEW_TURN = "cmd/skew_turn_pct"
CMD_FRONT = "cmd/front_track_pct"
CMD_REAR = "cmd/rear_track_pct"
CMD_STOP = "cmd/stop"
COMMAND_KEYS = (CMD_DRIVE, CMD_TURN, CMD_SKEW_TURN, CMD_FRONT, CMD_REAR, CMD_STOP)
TRACK_KEYS = {"front": CMD_FRONT, "rear": CMD_REAR}

# Names of the devices in Percepts.stale (ipd.core.perception).
COMPASS = "compass"
DWT = "dwt"
IR = "ir"


def is_stale(percepts: Percepts, device: str) -> bool:
    """True if ``device`` (or a sub-device such as ``dwt_front``) is past its timeout."""
    return any(s == device or s.startswith(device) for s in percepts.stale)


def blackboard_path(client: py_trees.blackboard.Client, key: str) -> str:
    """Where ``client``'s ``key`` lives in py_trees' storage (namespace and remapping applied)."""
    return client.remappings[Blackboard.absolute_name(client.namespace, key)]


class IPDBehaviour(py_trees.behaviour.Behaviour):
    """A py_trees behaviour with declared blackboard access under the runner's namespace."""

    READS: tuple[str, ...] = (PERCEPTS,)
    WRITES: tuple[str, ...] = ()

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name)
        self.profile = profile
        self.bb: py_trees.blackboard.Client | None = None
        self.namespace = DEFAULT_NAMESPACE
        self._read_paths: dict[str, str] = {}
        self._write_paths: dict[str, str] = {}

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' ``Behaviour.tick`` (2.x), step for step, without its per-tick costs that change
        nothing: the debug message is formatted only when py_trees logs at DEBUG, and the status is
        checked by type instead of against ``list(Status)`` rebuilt on every tick of every node (a
        test runs whole behaviours both ways and compares every tick)."""
        if _pt_logging.level < _pt_logging.Level.INFO:
            self.logger.debug(f"{self.__class__.__name__}.tick()")
        if self.status is not Status.RUNNING:
            self.initialise()
        # don't set self.status yet, terminate() may need to check what the current state is first
        new_status = self.update()
        if type(new_status) is not Status:
            self.logger.error(
                f"A behaviour returned an invalid status, setting to INVALID [{new_status}][{self.name}]"
            )
            new_status = Status.INVALID
        if new_status is not Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def setup(self, **kwargs: typing.Any) -> None:
        """Register this behaviour's keys under ``namespace`` (a kwarg of py_trees' setup)."""
        self.namespace = str(kwargs.get("namespace", DEFAULT_NAMESPACE))
        self.bb = self.attach_blackboard_client(name=self.name, namespace=self.namespace)
        self._read_paths, self._write_paths = {}, {}
        for key in self.READS:
            if key not in self.WRITES:
                self.bb.register_key(key=key, access=Access.READ)
        for key in self.WRITES:
            self.bb.register_key(key=key, access=Access.WRITE)

    # -- helpers -------------------------------------------------------------------------------------
    def _client(self) -> py_trees.blackboard.Client:
        if self.bb is None:  # ticked without setup: bind to the default namespace
            self.setup()
        assert self.bb is not None
        return self.bb

    # The 20 Hz tick is sacred (ARCHITECTURE.md): once py_trees has checked a key's access for this
    # client, and while no activity stream wants to see every access, the value is read or written
    # straight in py_trees' storage (the same dict py_trees uses), skipping its per-access checks.
    def read(self, key: str, default: typing.Any = None) -> typing.Any:
        path = self._read_paths.get(key)
        if path is not None and Blackboard.activity_stream is None:
            return Blackboard.storage.get(path, default)
        client = self._client()
        try:
            value = client.get(key)
        except KeyError:
            return default
        if "." not in key:
            self._read_paths[key] = blackboard_path(client, key)
        return value

    def write(self, key: str, value: typing.Any) -> None:
        path = self._write_paths.get(key)
        if path is not None and Blackboard.activity_stream is None:
            Blackboard.storage[path] = value
            return
        client = self._client()
        client.set(key, value)
        if "." not in key:
            self._write_paths[key] = blackboard_path(client, key)

    @property
    def percepts(self) -> Percepts:
        return self.read(PERCEPTS)

    def fail(self, why: str) -> Status:
        self.feedback_message = why
        return Status.FAILURE

    def extras(self) -> dict[str, typing.Any]:
        """Node-specific values for the runner's snapshot (guards and counters override)."""
        return {}
