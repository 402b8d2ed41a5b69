"""What the IPD can be told to do: one table of its behaviour kinds, and the messages that start them.

Each kind (thesis 3.2.2-3.2.3: Set Auxiliary Actuators, Set Behavior 1 = ascend, Set Behavior 2 =
descend) is one :class:`BehaviourKind` row: the JAUS message that triggers it, the tree it runs, the
lifecycle state it runs in (``ipd.service.lifecycle`` generates its Executing states and triggers
from this table), the secondary status code Report Component Status gives while it runs, the
inform message that reports it and the name an operator reads. The controller, the status page,
the console and ``ipd send`` all read this table; a new behaviour is one row here and its tree.

The message builders (:func:`set_behavior_message`, :func:`set_aux_message`,
:func:`wrench_message`) are what every OCU sends, so the presence vectors live in one place.

A row names its tree builder by reference (``"module:function"``) rather than importing it: an OCU
(``ipd send``, the console) reads this table and never loads the trees, and the supervisor resolves
every builder once, at service start (:meth:`BehaviourKind.tree_builder`), so no tick imports them.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jaus_codec as jc
from ipd.core.profile import PlatformProfile
from ipd.core.stair_geometry import StairParams

FRONT_AUX, REAR_AUX = 5, 6  # thesis 3.2.2: aux actuator 5 = front track, 6 = rear track
AUX_BITS = {k: 1 << (k - 1) for k in range(1, 9)}  # Set/Report Auxiliary Actuators: bit k-1 = aux k
# Set Behavior parameters 1 rise, 2 run, 3 steps and 5 heading (thesis table 3-6); 4, 6-8 unused.
STAIR_PARAMETERS = (1, 2, 3, 5)
SET_BEHAVIOR_PV = sum(1 << (k - 1) for k in STAIR_PARAMETERS)
# Set/Report Wrench Effort (RA 3.3): propulsive linear X (bit 0) and rotational Z (bit 5), the two
# a skid-steered tracked vehicle has.
WRENCH_PV = 0b100001
IDLE_CODE = 0  # Report Component Status secondary code while nothing runs


TreeBuilder = Callable[[Any, PlatformProfile, str], Any]
"""(target, profile, halt controller) -> the root of a fresh tree."""


@dataclass(frozen=True, slots=True)
class BehaviourKind:
    """One thing the IPD runs as a tree (a row of :data:`BEHAVIOURS`)."""

    kind: str  # lifecycle leaf (Ready_Executing_<kind>) and the trace's "behaviour"
    name: str  # what an operator reads
    trigger: type[jc.Message]  # the JAUS command that starts it
    behavior: int | None  # the Set Behavior number (thesis 3.2.1), None for aux actuators
    execute: str  # the lifecycle trigger that enters its state
    running_code: int  # Report Component Status secondary status code while it runs
    report: type[jc.Message]  # the inform message that reports it
    subscription: str  # ``ipd send subscribe`` name
    builder: str  # "module:function" of its tree builder (resolved by tree_builder)
    perception_mode: str | None  # a fresh signal chain in this mode at start; None keeps it
    spread_target: bool = False  # the builder takes the target's items (aux: front, rear degrees)

    def tree_builder(self) -> TreeBuilder:
        """The builder, imported now: (target, profile, halt controller) -> root."""
        module, _, name = self.builder.partition(":")
        build = getattr(importlib.import_module(module), name)
        if self.spread_target:
            return lambda target, profile, controller: build(*target, profile, controller)
        return build  # type: ignore[no-any-return]

    @property
    def report_code(self) -> int:
        """The inform message's command code (Report Behavior N carries N in the code)."""
        if self.behavior is not None:
            return self.report(behavior=self.behavior).command_code_of()  # type: ignore[call-arg]
        return self.report.COMMAND_CODE

    @property
    def label(self) -> str:
        """Name and trigger, as the console shows it: "ascend (Set Behavior 1)"."""
        return f"{self.name} (Set Behavior {self.behavior})" if self.behavior is not None else self.name


_BUILDERS = "ipd.trees.builders"
AUX_ACTUATORS = BehaviourKind(
    "AuxActuators", "aux actuators", jc.SetAuxiliaryActuators, None, "execute_aux", 1,
    jc.ReportAuxiliaryActuators, "aux", f"{_BUILDERS}:aux_actuator_tree", None, spread_target=True,
)  # fmt: skip
ASCEND = BehaviourKind(
    "Behavior1", "ascend", jc.SetBehavior, 1, "execute_behavior1", 2,
    jc.ReportBehavior, "behavior1", f"{_BUILDERS}:ascend_tree", "ascend",
)  # fmt: skip
DESCEND = BehaviourKind(
    "Behavior2", "descend", jc.SetBehavior, 2, "execute_behavior2", 3,
    jc.ReportBehavior, "behavior2", f"{_BUILDERS}:descend_tree", "descend",
)  # fmt: skip

BEHAVIOURS: tuple[BehaviourKind, ...] = (AUX_ACTUATORS, ASCEND, DESCEND)
BY_KIND = {b.kind: b for b in BEHAVIOURS}
BY_BEHAVIOR = {b.behavior: b for b in BEHAVIOURS if b.behavior is not None}
BY_RUNNING_CODE = {b.running_code: b for b in BEHAVIOURS}
BY_DIRECTION = {b.name: b for b in BEHAVIOURS if b.behavior is not None}  # "ascend" | "descend"


def running_code(kind: str | None) -> int:
    """Report Component Status secondary status code for the running kind (None: idle)."""
    return IDLE_CODE if kind is None else BY_KIND[kind].running_code


# How the last behaviour ended, in the second byte of Report Component Status's secondary status
# code (a 32-bit field whose meaning RA 3.3 leaves to the component): 0 while one runs or before
# any has ended. The low byte stays the running code.
OUTCOME_CODES = {"SUCCESS": 1, "FAILURE": 2, "EMERGENCY": 3, "STOPPED": 4}
BY_OUTCOME_CODE = {code: result for result, code in OUTCOME_CODES.items()}
OUTCOME_SHIFT = 8


def secondary_status(kind: str | None, last_outcome: dict[str, Any] | None) -> int:
    """The secondary status code: the running code, and once idle the last behaviour's outcome."""
    if kind is not None or last_outcome is None:
        return running_code(kind)
    return IDLE_CODE | OUTCOME_CODES.get(str(last_outcome.get("result")), 0) << OUTCOME_SHIFT


def read_secondary_status(code: int) -> tuple[int, str | None]:
    """(running code, last outcome or None) from a secondary status code."""
    return code & 0xFF, BY_OUTCOME_CODE.get(code >> OUTCOME_SHIFT & 0xFF)


def display_name(kind: str | None) -> str | None:
    return None if kind is None else BY_KIND[kind].name


# ------------------------------------------------------------------------------- what an OCU sends
def set_behavior_message(behavior: int, params: StairParams) -> jc.SetBehavior:
    """Set Behavior ``behavior`` for ``params`` (parameters 1, 2, 3, 5; thesis table 3-6).

    Rise, run and steps travel as unsigned integers (thesis table 3-4): ``params`` must be whole
    inches (``StairParams.checked(..., whole_inches=True)``), else this raises ValueError.
    """
    reason = params.problem(whole_inches=True)
    if reason:
        raise ValueError(reason)
    return jc.SetBehavior(
        behavior=behavior,
        presence_vector=SET_BEHAVIOR_PV,
        parameter_1=int(params.rise_in),
        parameter_2=int(params.run_in),
        parameter_3=int(params.steps),
        parameter_5=float(params.heading_deg),
    )


def set_aux_message(front_deg: float | None, rear_deg: float | None) -> jc.SetAuxiliaryActuators:
    """Set Auxiliary Actuators: front track (aux 5) and/or rear track (aux 6), degrees in, radians on
    the wire (flipper convention of ``ipd.core.profile``)."""
    pv, values = 0, {}
    for k, deg in ((FRONT_AUX, front_deg), (REAR_AUX, rear_deg)):
        if deg is not None:
            pv |= AUX_BITS[k]
            values[f"aux_actuator_{k}"] = math.radians(deg)
    return jc.SetAuxiliaryActuators(presence_vector=pv, **values)


def wrench_message(linear_pct: float, turn_pct: float) -> jc.SetWrenchEffort:
    """Set Wrench Effort to the Primitive Driver (tele-operation): propulsive linear X and
    rotational Z, percent."""
    return jc.SetWrenchEffort(
        presence_vector=WRENCH_PV, propulsive_linear_x=linear_pct, propulsive_rotational_z=turn_pct
    )
