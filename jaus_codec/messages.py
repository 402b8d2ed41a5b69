"""Every message of SPEC.md section 2 as a frozen dataclass, and the one registry of codes.

Field names are those of issue 2's JSON form; values are in engineering units (percent, radians,
degrees, metres, hertz). Optional fields are ``None`` when absent; ``presence_vector`` None means
"compute it from the fields that are not None" when encoding, and holds the vector as received
(reserved bits included) after decoding. The dynamic-configuration and event messages, whose layouts
are lists, live in :mod:`jaus_codec.dynamic`. Wire layouts follow OpenJAUS 3.3
(``libjaus/src/message/...``) for the standard messages and thesis tables 3-2..3-5 for the IPD's own.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

from jaus_codec import scaled as sc
from jaus_codec.errors import EncodeError
from jaus_codec.fields import Layout, TimeStamp, enum, float32, raw, scaled, time_stamp

_object_new = object.__new__

EMPTY = Layout(())


class Message:
    """Base of all message classes: wire code, layout and the fast constructor used by decoding."""

    COMMAND_CODE: ClassVar[int] = 0
    LAYOUT: ClassVar[Layout] = EMPTY
    #: Names of the dataclass fields, in order (filled in by :func:`_register`).
    FIELD_NAMES: ClassVar[tuple[str, ...]] = ()
    #: The template every decoded instance starts from (all optional fields None).
    _TEMPLATE: ClassVar[dict[str, object]] = {}

    def command_code_of(self) -> int:
        """The header command code this message travels under."""
        return self.COMMAND_CODE

    def values(self) -> dict[str, object]:
        """Field name -> value (the dataclass fields)."""
        return dict(self.__dict__)

    def present(self) -> tuple[str, ...]:
        """Names of the optional fields on the wire: those the presence vector's defined bits name
        (reserved bits, which OpenJAUS sets, say nothing); every field for a fixed layout."""
        layout = self.LAYOUT
        if not layout.presence:
            return layout.names
        pv = self.__dict__.get("presence_vector")
        if pv is None:
            return tuple(name for name in layout.names if self.__dict__.get(name) is not None)
        return layout.present(pv)

    @classmethod
    def fields_from_json(cls, fields: dict[str, object]) -> dict[str, object]:
        """Constructor arguments from the JSON form's ``fields`` (structured messages convert theirs)."""
        return fields

    def pack_data(self) -> bytes:
        """The encoded data buffer (what follows the 16-byte header)."""
        values = self.__dict__
        layout = self.LAYOUT
        if layout.presence:
            return layout.encode(values, values["presence_vector"])
        return layout.encode(values)

    @classmethod
    def from_data(cls, data: bytes, command_code: int, offset: int = 0) -> Message:
        """Decode ``data[offset:]`` (raises only :class:`~jaus_codec.errors.DecodeError`)."""
        message = _object_new(cls)
        values = message.__dict__
        values.update(cls._TEMPLATE)
        cls.LAYOUT.decode(data, offset, values)
        return message


# Registry: command code -> (class, extra fixed field values taken from the code).
REGISTRY: dict[int, tuple[type[Message], dict[str, object]]] = {}
BY_NAME: dict[str, type[Message]] = {}


def _finish(cls: type[Message]) -> None:
    cls.FIELD_NAMES = tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
    cls._TEMPLATE = {
        f.name: (f.default if f.default is not dataclasses.MISSING else None)
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
    }
    BY_NAME[cls.__name__] = cls


def _register(code: int, layout: Layout = EMPTY):
    def wrap(cls: type[Message]) -> type[Message]:
        cls.COMMAND_CODE = code
        cls.LAYOUT = layout
        _finish(cls)
        REGISTRY[code] = (cls, {})
        return cls

    return wrap


# --- core set 0x0001-0x0010 (OpenJAUS libjaus/src/message/command/core) ---------------------------
AUTHORITY = Layout((raw("authority_code", "B"),))
EMERGENCY = Layout((raw("emergency_code", "H"),))
SC_REF = Layout((raw("command_code", "H"), raw("instance_id", "B")))

#: ConfirmServiceConnection response codes, confirmServiceConnectionMessage.h: 0 successful,
#: 1 node not capable, 2 component not capable, 3 insufficient authority, 4 refused,
#: 5 invalid parameter, 6 command not supported.
SC_RESPONSE_CODES = range(7)
#: ConfirmComponentControl, confirmComponentControlMessage.h: 0 accepted, 1 not available
#: (JAUS_CONTROL_NOT_SUPPORTED), 2 insufficient authority (JAUS_CONTROL_NOT_ACCEPTED).
CONTROL_RESPONSE_CODES = range(3)
#: Report Component Status primary codes (RA 3.3): 0 initialize, 1 ready, 2 standby, 3 shutdown,
#: 4 failure, 5 emergency.
PRIMARY_STATUS_CODES = range(6)
#: Update rates of service connections: scaled unsigned short, 0..1092 Hz (OpenJAUS).
RATE_HZ = (sc.UNSIGNED_SHORT, 0.0, 1092.0)


@_register(0x0001, AUTHORITY)
@dataclass(frozen=True)
class SetComponentAuthority(Message):
    authority_code: int = 0


@_register(0x0002)
@dataclass(frozen=True)
class Shutdown(Message):
    pass


@_register(0x0003)
@dataclass(frozen=True)
class Standby(Message):
    pass


@_register(0x0004)
@dataclass(frozen=True)
class Resume(Message):
    pass


@_register(0x0005)
@dataclass(frozen=True)
class Reset(Message):
    pass


@_register(0x0006, EMERGENCY)
@dataclass(frozen=True)
class SetEmergency(Message):
    """Emergency code: bit 0 = transition to emergency (STOP), OpenJAUS setEmergencyMessage.c."""

    emergency_code: int = 1


@_register(0x0007, EMERGENCY)
@dataclass(frozen=True)
class ClearEmergency(Message):
    emergency_code: int = 1


@_register(
    0x0008,
    Layout(
        (raw("command_code", "H"), scaled("periodic_update_rate_hz", *RATE_HZ), raw("presence_vector", "I"))
    ),
)
@dataclass(frozen=True)
class CreateServiceConnection(Message):
    """``command_code`` is the code of the message to be sent periodically (not this message's)."""

    command_code: int = 0
    periodic_update_rate_hz: float = 0.0
    presence_vector: int = 0


@_register(
    0x0009,
    Layout(
        (
            raw("command_code", "H"),
            raw("instance_id", "B"),
            scaled("confirmed_periodic_update_rate_hz", *RATE_HZ),
            enum("response_code", "B", SC_RESPONSE_CODES),
        )
    ),
)
@dataclass(frozen=True)
class ConfirmServiceConnection(Message):
    command_code: int = 0
    instance_id: int = 0
    confirmed_periodic_update_rate_hz: float = 0.0
    response_code: int = 0


@_register(0x000A, SC_REF)
@dataclass(frozen=True)
class ActivateServiceConnection(Message):
    command_code: int = 0
    instance_id: int = 0


@_register(0x000B, SC_REF)
@dataclass(frozen=True)
class SuspendServiceConnection(Message):
    command_code: int = 0
    instance_id: int = 0


@_register(0x000C, SC_REF)
@dataclass(frozen=True)
class TerminateServiceConnection(Message):
    command_code: int = 0
    instance_id: int = 0


@_register(0x000D, AUTHORITY)
@dataclass(frozen=True)
class RequestComponentControl(Message):
    authority_code: int = 0


@_register(0x000E)
@dataclass(frozen=True)
class ReleaseComponentControl(Message):
    pass


@_register(0x000F, Layout((enum("response_code", "B", CONTROL_RESPONSE_CODES),)))
@dataclass(frozen=True)
class ConfirmComponentControl(Message):
    response_code: int = 0


@_register(0x0010)
@dataclass(frozen=True)
class RejectComponentControl(Message):
    pass


# --- core queries and informs ----------------------------------------------------------------------
@_register(0x2001)
@dataclass(frozen=True)
class QueryComponentAuthority(Message):
    pass


@_register(0x4001, AUTHORITY)
@dataclass(frozen=True)
class ReportComponentAuthority(Message):
    authority_code: int = 0


@_register(0x2002)
@dataclass(frozen=True)
class QueryComponentStatus(Message):
    pass


@_register(
    0x4002,
    Layout((enum("primary_status_code", "B", PRIMARY_STATUS_CODES), raw("secondary_status_code", "I"))),
)
@dataclass(frozen=True)
class ReportComponentStatus(Message):
    primary_status_code: int = 0
    secondary_status_code: int = 0


@_register(0x200D)
@dataclass(frozen=True)
class QueryComponentControl(Message):
    pass


@_register(
    0x400D,
    Layout(
        (
            raw("subsystem_id", "B"),
            raw("node_id", "B"),
            raw("component_id", "B"),
            raw("instance_id", "B"),
            raw("authority_code", "B"),
        )
    ),
)
@dataclass(frozen=True)
class ReportComponentControl(Message):
    subsystem_id: int = 0
    node_id: int = 0
    component_id: int = 0
    instance_id: int = 0
    authority_code: int = 0


@_register(0x2202)
@dataclass(frozen=True)
class QueryHeartbeatPulse(Message):
    pass


@_register(0x4202)
@dataclass(frozen=True)
class ReportHeartbeatPulse(Message):
    pass


# --- wrench effort (thesis table A-2, OpenJAUS setWrenchEffortMessage.c) ---------------------------
_PROPULSIVE = tuple(
    scaled(f"propulsive_{axis}", sc.SHORT, -100.0, 100.0)
    for axis in ("linear_x", "linear_y", "linear_z", "rotational_x", "rotational_y", "rotational_z")
)
_RESISTIVE = tuple(
    scaled(f"resistive_{axis}", sc.BYTE, 0.0, 100.0)
    for axis in ("linear_x", "linear_y", "linear_z", "rotational_x", "rotational_y", "rotational_z")
)
WRENCH = Layout(_PROPULSIVE + _RESISTIVE, presence="H")


@_register(0x0405, WRENCH)
@dataclass(frozen=True)
class SetWrenchEffort(Message):
    """Propulsive efforts -100..100 % (scaled short), resistive 0..100 % (scaled byte)."""

    presence_vector: int | None = None
    propulsive_linear_x: float | None = None
    propulsive_linear_y: float | None = None
    propulsive_linear_z: float | None = None
    propulsive_rotational_x: float | None = None
    propulsive_rotational_y: float | None = None
    propulsive_rotational_z: float | None = None
    resistive_linear_x: float | None = None
    resistive_linear_y: float | None = None
    resistive_linear_z: float | None = None
    resistive_rotational_x: float | None = None
    resistive_rotational_y: float | None = None
    resistive_rotational_z: float | None = None


@_register(0x4405, WRENCH)
@dataclass(frozen=True)
class ReportWrenchEffort(Message):
    presence_vector: int | None = None
    propulsive_linear_x: float | None = None
    propulsive_linear_y: float | None = None
    propulsive_linear_z: float | None = None
    propulsive_rotational_x: float | None = None
    propulsive_rotational_y: float | None = None
    propulsive_rotational_z: float | None = None
    resistive_linear_x: float | None = None
    resistive_linear_y: float | None = None
    resistive_linear_z: float | None = None
    resistive_rotational_x: float | None = None
    resistive_rotational_y: float | None = None
    resistive_rotational_z: float | None = None


# --- global pose (OpenJAUS reportGlobalPoseMessage.c, PV bits 0-8) ---------------------------------
POSE = Layout(
    (
        scaled("latitude_deg", sc.INTEGER, -90.0, 90.0),
        scaled("longitude_deg", sc.INTEGER, -180.0, 180.0),
        scaled("elevation_m", sc.INTEGER, -10000.0, 35000.0),
        scaled("position_rms_m", sc.UNSIGNED_INTEGER, 0.0, 100.0),
        scaled("roll_rad", sc.SHORT, -sc.JAUS_PI, sc.JAUS_PI),
        scaled("pitch_rad", sc.SHORT, -sc.JAUS_PI, sc.JAUS_PI),
        scaled("yaw_rad", sc.SHORT, -sc.JAUS_PI, sc.JAUS_PI),
        scaled("attitude_rms_rad", sc.UNSIGNED_SHORT, 0.0, sc.JAUS_PI),
        time_stamp("time_stamp"),
    ),
    presence="H",
)


@_register(0x4402, POSE)
@dataclass(frozen=True)
class ReportGlobalPose(Message):
    presence_vector: int | None = None
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    elevation_m: float | None = None
    position_rms_m: float | None = None
    roll_rad: float | None = None
    pitch_rad: float | None = None
    yaw_rad: float | None = None
    attitude_rms_rad: float | None = None
    time_stamp: TimeStamp | None = None


# --- IPD auxiliary actuators (thesis table 3-2) ----------------------------------------------------
AUX = Layout(
    tuple(scaled(f"aux_actuator_{k}", sc.SHORT, -100.0, 100.0) for k in range(1, 5))
    + tuple(scaled(f"aux_actuator_{k}", sc.SHORT, -sc.JAUS_PI, sc.JAUS_PI) for k in range(5, 9)),
    presence="H",
)


@_register(0x1FF1, AUX)
@dataclass(frozen=True)
class SetAuxiliaryActuators(Message):
    """Aux 1-4 linear, -100..100 %; aux 5-8 rotational, -pi..pi rad (Andros: 5 front, 6 rear track)."""

    presence_vector: int | None = None
    aux_actuator_1: float | None = None
    aux_actuator_2: float | None = None
    aux_actuator_3: float | None = None
    aux_actuator_4: float | None = None
    aux_actuator_5: float | None = None
    aux_actuator_6: float | None = None
    aux_actuator_7: float | None = None
    aux_actuator_8: float | None = None


@_register(0x5FF1, AUX)
@dataclass(frozen=True)
class ReportAuxiliaryActuators(Message):
    presence_vector: int | None = None
    aux_actuator_1: float | None = None
    aux_actuator_2: float | None = None
    aux_actuator_3: float | None = None
    aux_actuator_4: float | None = None
    aux_actuator_5: float | None = None
    aux_actuator_6: float | None = None
    aux_actuator_7: float | None = None
    aux_actuator_8: float | None = None


# --- queries whose data is the presence vector of the report they ask for --------------------------
def _query_layout(report: Layout) -> Layout:
    return Layout((raw("presence_vector", "H", mask=report.mask),))


class _Query(Message):
    """Query whose ``presence_vector`` None asks for every field of the report."""

    def pack_data(self) -> bytes:
        values = self.__dict__
        if values["presence_vector"] is None:
            values = dict(values, presence_vector=self.LAYOUT.fields[0].mask)
        return self.LAYOUT.encode(values)


@_register(0x2405, _query_layout(WRENCH))
@dataclass(frozen=True)
class QueryWrenchEffort(_Query):
    presence_vector: int | None = None


@_register(0x2402, _query_layout(POSE))
@dataclass(frozen=True)
class QueryGlobalPose(_Query):
    presence_vector: int | None = None


@_register(0x3FF1, _query_layout(AUX))
@dataclass(frozen=True)
class QueryAuxiliaryActuators(_Query):
    presence_vector: int | None = None


# --- IPD behaviours X = 1..8 (thesis table 3-4; codes of table 3-1) --------------------------------
BEHAVIOR = Layout(
    tuple(raw(f"parameter_{k}", "I") for k in range(1, 5))
    + tuple(float32(f"parameter_{k}") for k in range(5, 9)),
    presence="H",
)
BEHAVIORS = range(1, 9)


class _Behavior(Message):
    """Behaviour messages carry ``behavior`` (1..8) in the code: base + behaviour."""

    CODE_BASE: ClassVar[int] = 0

    def command_code_of(self) -> int:
        behavior = self.__dict__["behavior"]
        if type(behavior) is not int or behavior not in BEHAVIORS:
            raise EncodeError(f"behavior must be 1..8, got {behavior!r}")
        return self.CODE_BASE + behavior


def _register_behavior(base: int, layout: Layout):
    def wrap(cls: type[_Behavior]) -> type[_Behavior]:
        cls.CODE_BASE = base
        cls.COMMAND_CODE = base + 1
        cls.LAYOUT = layout
        _finish(cls)
        for behavior in BEHAVIORS:
            REGISTRY[base + behavior] = (cls, {"behavior": behavior})
        return cls

    return wrap


@_register_behavior(0x1FF1, BEHAVIOR)
@dataclass(frozen=True)
class SetBehavior(_Behavior):
    """Parameters 1-4 unsigned int, 5-8 float32 (table 3-4).

    Stairs (table 3-6): 1 rise (in), 2 run (in), 3 number of steps, 5 stair heading (deg).
    """

    behavior: int = 1
    presence_vector: int | None = None
    parameter_1: int | None = None
    parameter_2: int | None = None
    parameter_3: int | None = None
    parameter_4: int | None = None
    parameter_5: float | None = None
    parameter_6: float | None = None
    parameter_7: float | None = None
    parameter_8: float | None = None


@_register_behavior(0x5FF1, BEHAVIOR)
@dataclass(frozen=True)
class ReportBehavior(_Behavior):
    behavior: int = 1
    presence_vector: int | None = None
    parameter_1: int | None = None
    parameter_2: int | None = None
    parameter_3: int | None = None
    parameter_4: int | None = None
    parameter_5: float | None = None
    parameter_6: float | None = None
    parameter_7: float | None = None
    parameter_8: float | None = None


class _BehaviorQuery(_Behavior, _Query):
    pass


@_register_behavior(0x3FF1, _query_layout(BEHAVIOR))
@dataclass(frozen=True)
class QueryBehavior(_BehaviorQuery):
    behavior: int = 1
    presence_vector: int | None = None


# --- anything else ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Unknown(Message):
    """A code the codec does not know: its data bytes kept untouched, so forwarding loses nothing."""

    command_code: int = 0
    data: bytes = b""

    def command_code_of(self) -> int:
        code = self.command_code
        if type(code) is not int or not 0 <= code <= 0xFFFF:
            raise EncodeError(f"command_code must be 0..0xFFFF, got {code!r}")
        return code

    def pack_data(self) -> bytes:
        if not isinstance(self.data, (bytes, bytearray)):
            raise EncodeError("Unknown.data must be bytes")
        return bytes(self.data)

    @classmethod
    def from_data(cls, data: bytes, command_code: int, offset: int = 0) -> Message:
        message = _object_new(cls)
        message.__dict__.update(command_code=command_code, data=bytes(data[offset:]))
        return message


_finish(Unknown)


def message_class(code: int) -> tuple[type[Message], dict[str, object]]:
    """Class (and fixed values) registered for a command code; Unknown if none."""
    return REGISTRY.get(code, (Unknown, {}))


__all__ = ["BY_NAME", "REGISTRY", "Message", "message_class", *sorted(BY_NAME)]
