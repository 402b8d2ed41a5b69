"""The IPD lifecycle (RA 3.3 states, thesis fig. 3-2 inside Ready): every transition of the table."""

from __future__ import annotations

import pytest

from ipd.service.lifecycle import (
    EMERGENCY,
    FAILURE,
    INITIALIZE,
    READY,
    SHUTDOWN,
    STANDBY,
    TRANSITIONS,
    TRIGGERS,
    Lifecycle,
)


def _at(state: str) -> Lifecycle:
    """A lifecycle driven to ``state`` through legal transitions."""
    lc = Lifecycle()
    paths = {
        "Initialize": [],
        "Ready_Idle": ["initialized"],
        "Ready_Executing_AuxActuators": ["initialized", "execute_aux"],
        "Ready_Executing_Behavior1": ["initialized", "execute_behavior1"],
        "Ready_Executing_Behavior2": ["initialized", "execute_behavior2"],
        "Standby": ["initialized", "standby"],
        "Emergency": ["set_emergency"],
        "Failure": ["initialized", "fail"],
        "Shutdown": ["shutdown"],
    }
    for trigger in paths[state]:
        assert lc.fire(trigger)
    assert lc.state == state
    return lc


LEAVES = [
    "Initialize",
    "Ready_Idle",
    "Ready_Executing_AuxActuators",
    "Ready_Executing_Behavior1",
    "Ready_Executing_Behavior2",
    "Standby",
    "Emergency",
    "Failure",
    "Shutdown",
]

# Expected destination of each trigger from each leaf; absent = refused.
EXPECTED = {
    "initialized": {"Initialize": "Ready_Idle"},
    "standby": {s: "Standby" for s in LEAVES if s.startswith("Ready")},
    "resume": {"Standby": "Ready_Idle"},
    "reset": {s: "Initialize" for s in LEAVES if s.startswith(("Ready", "Standby", "Failure"))},
    "set_emergency": {s: "Emergency" for s in LEAVES if s not in ("Emergency", "Shutdown")},
    "clear_emergency": {"Emergency": "Standby"},
    "fail": {s: "Failure" for s in LEAVES if s.startswith(("Ready", "Standby"))},
    "shutdown": {s: "Shutdown" for s in LEAVES if s != "Shutdown"},
    "execute_aux": {s: "Ready_Executing_AuxActuators" for s in LEAVES if s.startswith("Ready")},
    "execute_behavior1": {s: "Ready_Executing_Behavior1" for s in LEAVES if s.startswith("Ready")},
    "execute_behavior2": {s: "Ready_Executing_Behavior2" for s in LEAVES if s.startswith("Ready")},
    "complete": {s: "Ready_Idle" for s in LEAVES if s.startswith("Ready_Executing")},
}


def test_every_trigger_is_covered():
    assert set(EXPECTED) == set(TRIGGERS)
    assert {t["trigger"] for t in TRANSITIONS} == set(TRIGGERS)


@pytest.mark.parametrize("trigger", sorted(EXPECTED))
@pytest.mark.parametrize("state", LEAVES)
def test_transition_table(state: str, trigger: str):
    lc = _at(state)
    destination = EXPECTED[trigger].get(state)
    assert lc.fire(trigger) is (destination is not None)
    assert lc.state == (destination or state)


def test_status_codes_are_ra33():
    codes = {
        "Initialize": INITIALIZE,
        "Ready_Idle": READY,
        "Ready_Executing_Behavior1": READY,
        "Standby": STANDBY,
        "Shutdown": SHUTDOWN,
        "Failure": FAILURE,
        "Emergency": EMERGENCY,
    }
    for state, code in codes.items():
        assert _at(state).status_code == code
    assert (INITIALIZE, READY, STANDBY, SHUTDOWN, FAILURE, EMERGENCY) == (0, 1, 2, 3, 4, 5)


@pytest.mark.parametrize(
    "trigger", ["complete", "standby", "set_emergency", "fail", "shutdown", "reset", "execute_behavior2"]
)
def test_every_exit_from_executing_halts(trigger: str):
    halted: list[str] = []
    lc = Lifecycle(on_halt=halted.append)
    lc.fire("initialized")
    lc.fire("execute_behavior1")
    assert lc.fire(trigger)
    assert halted == ["Ready_Executing_Behavior1"]


def test_no_halt_without_executing_and_changes_reported():
    halted: list[str] = []
    changes: list[tuple[str, str, str]] = []
    lc = Lifecycle(on_halt=halted.append, on_change=lambda *c: changes.append(c))
    lc.fire("initialized")
    lc.fire("standby")
    lc.fire("resume")
    assert halted == []
    assert changes == [
        ("Initialize", "Ready_Idle", "initialized"),
        ("Ready_Idle", "Standby", "standby"),
        ("Standby", "Ready_Idle", "resume"),
    ]
    assert lc.fire("resume") is False
    assert len(changes) == 3


def test_running_and_unknown_trigger():
    lc = _at("Ready_Executing_Behavior2")
    assert lc.running == "Behavior2"
    assert _at("Ready_Idle").running is None
    with pytest.raises(ValueError):
        lc.fire("fly")
