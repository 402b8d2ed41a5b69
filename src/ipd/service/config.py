"""The service's config file for a real robot: serial ports, the platform profile, the JAUS node.

TOML (read with the standard library's ``tomllib``). Every key is optional except the three
serial ports, which a real robot needs; unknown keys are an error, so a typo is not silently
ignored. Example (also in the README)::

    profile = "andros"

    [serial]
    compass = "/dev/ttyUSB0"        # PNI TCM2-20, 38400 baud (thesis 2.3.3)
    sensor_board = "/dev/ttyUSB1"   # IR + DWT channels through the TLC545 (thesis 2.3.1, 2.3.2)
    andros = "/dev/ttyUSB2"         # Andros embedded controller, at most 5 Hz (thesis 2.1)

    [jaus]
    bind = "0.0.0.0:3794"
    subsystem = 1
    node = 1
    instance = 1
    subsystem_name = "Andros"       # Report Identification (subsystem); node_name: the node's
    peers = ["192.168.1.20:3794"]   # heartbeats go here too (judp://HOST:PORT for JUDP only)
    allow = ["192.168.1.0/24", 2]   # who may command: IP networks, JAUS subsystem IDs

    [jaus.component_names]           # Report Identification (component), by role
    ipd = "Intelligent Primitive Driver"

    [trace]
    path = "/var/log/ipd/trace.jsonl"
    max_bytes = 67108864
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ipd.core.profile import PROFILES, PlatformProfile
from ipd.service.access import AllowList
from ipd.service.discovery import DEFAULT_COMPONENT_NAMES, NODE_MANAGER, Identity, Peer, parse_peers
from ipd.service.hostport import parse_host_port
from ipd.service.node import GLOBAL_POSE_SENSOR, IPD, PRIMITIVE_DRIVER

DEFAULT_BIND = "127.0.0.1:3794"


class ConfigError(ValueError):
    """A config file that cannot be used; the message is one line naming the file and the key."""


@dataclass(frozen=True, slots=True)
class SerialPorts:
    compass: str
    sensor_board: str
    andros: str


@dataclass(frozen=True, slots=True)
class ServiceConfig:
    profile: PlatformProfile
    serial: SerialPorts | None = None
    bind: str = DEFAULT_BIND
    subsystem: int = 1
    node: int = 1
    instance: int = 1
    trace_path: str | None = None
    trace_max_bytes: int | None = None
    identity: Identity = field(default_factory=Identity)
    peers: tuple[Peer, ...] = ()
    allow: AllowList | None = None


_TOP = {"profile", "serial", "jaus", "trace"}
_SERIAL = {"compass", "sensor_board", "andros"}
_JAUS = {
    "bind",
    "subsystem",
    "node",
    "instance",
    "subsystem_name",
    "node_name",
    "component_names",
    "peers",
    "allow",
}
#: ``[jaus.component_names]`` keys: the roles of the node's components.
ROLES = {
    "node_manager": NODE_MANAGER,
    "primitive_driver": PRIMITIVE_DRIVER,
    "global_pose_sensor": GLOBAL_POSE_SENSOR,
    "ipd": IPD,
}
_TRACE = {"path", "max_bytes"}


def _table(data: dict[str, Any], key: str, allowed: set[str], where: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: [{key}] must be a table")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {key}.{unknown[0]}")
    return value


def _byte(value: Any, name: str, where: str) -> int:
    if type(value) is not int or not 0 <= value <= 255:
        raise ConfigError(f"{where}: jaus.{name} must be an integer 0..255")
    return value


def load_config(path: str | Path) -> ServiceConfig:
    """Read and validate a config file; any problem raises :class:`ConfigError` (one line)."""
    where = str(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ConfigError(f"{where}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML: {str(exc).splitlines()[0]}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not a text file (byte {exc.start} is not UTF-8)") from None
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]}")
    name = data.get("profile", "andros")
    if name not in PROFILES:
        raise ConfigError(f"{where}: unknown profile {name!r} (known: {', '.join(sorted(PROFILES))})")
    serial = _table(data, "serial", _SERIAL, where)
    ports = None
    if serial:
        missing = sorted(_SERIAL - set(serial))
        if missing:
            raise ConfigError(f"{where}: serial.{missing[0]} is missing")
        for key, value in serial.items():
            if not isinstance(value, str) or not value:
                raise ConfigError(f"{where}: serial.{key} must be a device path")
        ports = SerialPorts(**serial)
    jaus = _table(data, "jaus", _JAUS, where)
    bind = jaus.get("bind", DEFAULT_BIND)
    if not isinstance(bind, str):
        raise ConfigError(f'{where}: jaus.bind must be a string "HOST:PORT", not {bind!r}')
    try:
        parse_host_port(bind)
    except ValueError as exc:
        raise ConfigError(f"{where}: jaus.bind: {exc}") from None
    identity, peers, allow = _discovery(jaus, where)
    trace = _table(data, "trace", _TRACE, where)
    trace_path = trace.get("path")
    if trace_path is not None and (not isinstance(trace_path, str) or not trace_path):
        raise ConfigError(f"{where}: trace.path must be a file path")
    max_bytes = trace.get("max_bytes")
    if max_bytes is not None and (type(max_bytes) is not int or max_bytes < 4096):
        raise ConfigError(f"{where}: trace.max_bytes must be an integer >= 4096")
    return ServiceConfig(
        profile=PROFILES[name],
        serial=ports,
        bind=bind,
        subsystem=_byte(jaus.get("subsystem", 1), "subsystem", where),
        node=_byte(jaus.get("node", 1), "node", where),
        instance=_byte(jaus.get("instance", 1), "instance", where),
        trace_path=trace_path,
        trace_max_bytes=max_bytes,
        identity=identity,
        peers=peers,
        allow=allow,
    )


def _name(value: Any, key: str, where: str) -> str:
    # Report Identification holds 79 ASCII characters (OpenJAUS JAUS_IDENTIFICATION_LENGTH_BYTES - 1).
    if not isinstance(value, str) or not value or len(value) > 79 or not value.isascii() or "\0" in value:
        raise ConfigError(f"{where}: jaus.{key} must be 1..79 ASCII characters")
    return value


def _discovery(jaus: dict[str, Any], where: str) -> tuple[Identity, tuple[Peer, ...], AllowList | None]:
    names = jaus.get("component_names", {})
    if not isinstance(names, dict):
        raise ConfigError(f"{where}: [jaus.component_names] must be a table")
    components = dict(DEFAULT_COMPONENT_NAMES)
    for role, value in names.items():
        if role not in ROLES:
            raise ConfigError(f"{where}: unknown key jaus.component_names.{role} (roles: {', '.join(ROLES)})")
        components[ROLES[role]] = _name(value, f"component_names.{role}", where)
    identity = Identity(
        _name(jaus.get("subsystem_name", "Andros"), "subsystem_name", where),
        _name(jaus.get("node_name", "IPD node"), "node_name", where),
        components,
    )
    peers = jaus.get("peers", [])
    if not isinstance(peers, list) or not all(isinstance(p, str) for p in peers):
        raise ConfigError(f'{where}: jaus.peers must be a list of "HOST:PORT" strings')
    try:
        parsed = parse_peers(peers)
    except ValueError as exc:
        raise ConfigError(f"{where}: jaus.peers: {exc}") from None
    allow = None
    if "allow" in jaus:
        if not isinstance(jaus["allow"], list):
            raise ConfigError(f"{where}: jaus.allow must be a list of IP networks and subsystem IDs")
        try:
            allow = AllowList.parse(jaus["allow"])
        except ValueError as exc:
            raise ConfigError(f"{where}: jaus.allow: {exc}") from None
    return identity, parsed, allow
