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
Clients are registered once per name and access (:func:`blackboard_client`): every Set Behavior
builds a fresh tree of the same node names, which reuses the clients of the last one.
"""

from __future__ import annotations

import typing

import py_trees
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
EVIDENCE = "evidence/climb"
"""The ``ClimbEvidence`` the evidence guard keeps (travel, pitch extremes, the count's history)."""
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

LEVEL_DEG = 4.0
"""|pitch| within this is level (the body on the floor or a landing): the thesis's +-4 deg alignment
band, 20 sd of the TCM2 tilt noise, far under a flight's 30-40 deg."""

# Names of the devices in Percepts.stale (ipd.core.perception).
COMPASS = "compass"
DWT = "dwt"
IR = "ir"


_CLIENTS: dict[tuple[str, str, tuple[str, ...], tuple[str, ...]], py_trees.blackboard.Client] = {}


def blackboard_client(
    name: str, namespace: str, reads: tuple[str, ...] = (), writes: tuple[str, ...] = ()
) -> py_trees.blackboard.Client:
    """The blackboard client ``name`` under ``namespace`` with read access to ``reads`` and write
    access to ``writes`` (a key in both is written): created and its keys registered the first time
    it is asked for, the same client after that (while py_trees' blackboard still knows it:
    ``Blackboard.clear()`` forgets it).

    py_trees' blackboard keeps every client ever made (``Blackboard.clients``, and its id in each key's
    metadata) until it is cleared; a new client per node per start would add a tree's worth (about 60
    clients, 150 keys) to it at every Set Behavior, and registering them was most of a tree's setup,
    paid inside the tick that starts the behaviour (tools/bench_runner.py: ``start_tick_ms``)."""
    key = (namespace, name, reads, writes)
    client = _CLIENTS.get(key)
    if client is None or client.id() not in py_trees.blackboard.Blackboard.clients:
        client = py_trees.blackboard.Client(name=name, namespace=namespace)
        for k in reads:
            if k not in writes:
                client.register_key(key=k, access=Access.READ)
        for k in writes:
            client.register_key(key=k, access=Access.WRITE)
        _CLIENTS[key] = client
    return client


def is_stale(percepts: Percepts, device: str) -> bool:
    """True if ``device`` (or a sub-device such as ``dwt_front``) is past its timeout."""
    return any(s == device or s.startswith(device) for s in percepts.stale)


class IPDBehaviour(py_trees.behaviour.Behaviour):
    """A py_trees behaviour with declared blackboard access under the runner's namespace."""

    READS: tuple[str, ...] = (PERCEPTS,)
    WRITES: tuple[str, ...] = ()

    def __init__(self, name: str, profile: PlatformProfile = ANDROS) -> None:
        super().__init__(name)
        self.profile = profile
        self.bb: py_trees.blackboard.Client | None = None
        self.namespace = DEFAULT_NAMESPACE

    def setup(self, **kwargs: typing.Any) -> None:
        """Register this behaviour's keys under ``namespace`` (a kwarg of py_trees' setup)."""
        self.namespace = str(kwargs.get("namespace", DEFAULT_NAMESPACE))
        self.bb = blackboard_client(self.name, self.namespace, self.READS, self.WRITES)
        self.blackboards = [self.bb]

    # -- helpers -------------------------------------------------------------------------------------
    def _client(self) -> py_trees.blackboard.Client:
        if self.bb is None:  # ticked without setup: bind to the default namespace
            self.setup()
        assert self.bb is not None
        return self.bb

    def read(self, key: str, default: typing.Any = None) -> typing.Any:
        """``key`` through this behaviour's blackboard client (``default`` while nothing has written it).

        Read and written as the client's attributes (py_trees' ``client.key``, with its access checks):
        ``Client.get``/``set`` add only the parsing of nested names (``key.attribute``), which no key
        here has, and a tree tick reads or writes the blackboard some 25 times."""
        try:
            return getattr(self.bb if self.bb is not None else self._client(), key)
        except KeyError:
            return default

    def write(self, key: str, value: typing.Any) -> None:
        setattr(self.bb if self.bb is not None else self._client(), key, value)

    @property
    def percepts(self) -> Percepts:
        return self.read(PERCEPTS)

    def fail(self, why: str) -> Status:
        self.feedback_message = why
        return Status.FAILURE

    def extras(self) -> dict[str, typing.Any]:
        """Node-specific values for the runner's snapshot (guards and counters override)."""
        return {}
