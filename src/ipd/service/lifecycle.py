"""The IPD's lifecycle: a hierarchical state machine on ``transitions``, declared as data.

The JAUS component states of RA 3.3 (Initialize, Standby, Ready, Emergency, Failure, Shutdown) with
the thesis's program logic (fig. 3-2, section 3.2.3) inside Ready: the IPD waits in ``Idle`` for an
IPD command, runs it in ``Executing`` (the aux-actuator tree of fig. 3-3, or behaviour 1 = ascend /
behaviour 2 = descend), and returns to ``Idle`` when the command completes.

Readings taken where RA 3.3 and its reference implementation (OpenJAUS 3.3) leave room:

* Clear Emergency returns to Standby (as OpenJAUS does): the operator resumes on purpose.
* Reset is refused in Emergency: only Clear Emergency leaves an emergency stop.
* Initialize moves to Ready only once the controller reports healthy sensors (``initialized``),
  which is how Reset "recovers once the sensor is back".
* Every exit from an Executing substate - completion, a new command, Standby, Emergency, Failure,
  Shutdown, Reset - calls ``on_halt`` so the running tree is halted cleanly; the leaves carry the
  exit callback, so even a new command that replaces a running one halts the old tree first.
"""

from __future__ import annotations

from collections.abc import Callable

from transitions.extensions import HierarchicalMachine

from ipd.service.behaviours import BEHAVIOURS

# RA 3.3 primary status codes (Report Component Status), as OpenJAUS's JausState enumerates them.
INITIALIZE, READY, STANDBY, SHUTDOWN, FAILURE, EMERGENCY = 0, 1, 2, 3, 4, 5

# One Executing leaf per behaviour kind, entered by its own trigger (ipd.service.behaviours).
EXECUTING_LEAVES = tuple(b.kind for b in BEHAVIOURS)

STATES: list = [
    "Initialize",
    "Standby",
    {
        "name": "Ready",
        "initial": "Idle",
        "children": [
            "Idle",
            {
                "name": "Executing",
                "children": [{"name": leaf, "on_exit": "_left_executing"} for leaf in EXECUTING_LEAVES],
            },
        ],
    },
    "Emergency",
    "Failure",
    "Shutdown",
]

_ALIVE = ["Initialize", "Standby", "Ready", "Emergency", "Failure"]

# trigger, source(s), destination. A source that is a parent state covers all its substates.
TRANSITIONS: list[dict] = [
    {"trigger": "initialized", "source": "Initialize", "dest": "Ready"},
    {"trigger": "standby", "source": "Ready", "dest": "Standby"},
    {"trigger": "resume", "source": "Standby", "dest": "Ready"},
    {"trigger": "reset", "source": ["Standby", "Ready", "Failure"], "dest": "Initialize"},
    {
        "trigger": "set_emergency",
        "source": ["Initialize", "Standby", "Ready", "Failure"],
        "dest": "Emergency",
    },
    {"trigger": "clear_emergency", "source": "Emergency", "dest": "Standby"},
    {"trigger": "fail", "source": ["Standby", "Ready"], "dest": "Failure"},
    {"trigger": "shutdown", "source": _ALIVE, "dest": "Shutdown"},
    *({"trigger": b.execute, "source": "Ready", "dest": f"Ready_Executing_{b.kind}"} for b in BEHAVIOURS),
    {"trigger": "complete", "source": "Ready_Executing", "dest": "Ready_Idle"},
]

TRIGGERS: tuple[str, ...] = tuple(dict.fromkeys(t["trigger"] for t in TRANSITIONS))

_STATUS_BY_TOP = {
    "Initialize": INITIALIZE,
    "Ready": READY,
    "Standby": STANDBY,
    "Shutdown": SHUTDOWN,
    "Failure": FAILURE,
    "Emergency": EMERGENCY,
}
STATE_NAMES = {code: name for name, code in _STATUS_BY_TOP.items()}  # status code -> RA 3.3 state


class Lifecycle:
    """The model the machine drives. ``fire`` never raises: a trigger not valid now returns False."""

    state: str

    def __init__(
        self,
        on_halt: Callable[[str], None] | None = None,
        on_change: Callable[[str, str, str], None] | None = None,
    ) -> None:
        """``on_halt(leaving_state)`` runs on every exit from an Executing leaf;
        ``on_change(previous, state, trigger)`` after every transition made through :meth:`fire`."""
        self._on_halt = on_halt
        self._on_change = on_change
        self.machine = HierarchicalMachine(
            model=self,
            states=STATES,
            transitions=TRANSITIONS,
            initial="Initialize",
            auto_transitions=False,
            ignore_invalid_triggers=False,
        )

    def fire(self, trigger: str) -> bool:
        """Apply ``trigger``; False (and no change) when the current state does not allow it."""
        if trigger not in TRIGGERS:
            raise ValueError(f"unknown trigger {trigger!r}")
        if not self.may(trigger):
            return False
        previous = self.state
        done = bool(self.trigger(trigger))
        if done and self._on_change is not None:
            self._on_change(previous, self.state, trigger)
        return done

    def may(self, trigger: str) -> bool:
        return bool(self.may_trigger(trigger))  # type: ignore[attr-defined]  # added by the machine

    @property
    def top(self) -> str:
        """The RA 3.3 state: the first part of the nested name."""
        return self.state.split("_", 1)[0]

    @property
    def status_code(self) -> int:
        """RA 3.3 primary status code for Report Component Status."""
        return _STATUS_BY_TOP[self.top]

    @property
    def running(self) -> str | None:
        """The running behaviour's kind (``ipd.service.behaviours``) while Executing, else None."""
        parts = self.state.split("_")
        return parts[2] if len(parts) == 3 else None

    @property
    def idle(self) -> bool:
        return self.state == "Ready_Idle"

    def _left_executing(self) -> None:
        if self._on_halt is not None:
            self._on_halt(self.state)
