"""``ipd run``: the controller service, component 99 on a JAUS node over UDP.

By default the robot is the simulated Andros on one fixed staircase (``--stairs``). The simulator
places the robot when it is built, so the world is built for one direction: ``--start bottom`` (the
default) puts the robot on the floor before the first riser, facing up the flight (Set Behavior 1,
ascend); ``--start top`` on the top landing facing the edge (Set Behavior 2, descend). The
controller is never told: as with a real robot, commanding a descent at the foot of the stairs is
the operator's mistake (the tree looks for a landing edge that is not there).

``--config FILE`` names the serial ports and the profile of a real robot instead.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from typing import Any

from ipd.cli import UsageError
from ipd.cli import args as kinds
from ipd.cli.args import TRACE_FORMATS, output_file
from ipd.service.config import ConfigError, ServiceConfig, load_config
from ipd.service.hostport import parse_host_port

DEFAULT_STAIRS = "7,11,12,0"
# A part must hold its header, a repeat of the running tree and some ticks: a tick line is about
# 1.4 KB (docs/trace_format.md), a tree line a few KB; 64 KiB keeps ~40 ticks (2 s) a part.
TRACE_MIN_BYTES = 64 * 1024
# The simulation's speed factor: 1000x real time is a 50 us period, about the tick's own compute
# time (docs/PERFORMANCE.md); beyond that the loop only runs behind.
SPEED_MAX = 1000.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", help="TOML config for a real robot (serial ports, profile)")
    p.add_argument(
        "--stairs",
        metavar="RISE,RUN,STEPS,HEADING",
        type=kinds.stairs,
        default=DEFAULT_STAIRS,
        help=f"the simulated staircase: rise and run (in), steps, heading (deg); default {DEFAULT_STAIRS}",
    )
    p.add_argument(
        "--start",
        choices=("bottom", "top"),
        default="bottom",
        help="simulated robot at the foot of the flight (to ascend) or on the top landing (to descend)",
    )
    p.add_argument("--seed", type=kinds.seed, default=0, help="seed of the simulated sensors")
    p.add_argument(
        "--world", choices=("kinematic", "physics"), default="kinematic",
        help="the simulated world: kinematic, or world B on MuJoCo (docs/physics_world.md)",
    )  # fmt: skip
    p.add_argument(
        "--record", metavar="FILE", help="write a trace of every tick (JSON lines, docs/trace_format.md)"
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace a trace already at --record FILE (default: refuse)"
    )
    p.add_argument(
        "--trace-max-bytes",
        type=kinds.integer(TRACE_MIN_BYTES),
        default=None,
        help=f"rotate the trace at this size (at least {TRACE_MIN_BYTES})",
    )
    p.add_argument("--bind", metavar="HOST:PORT", default=None, help="UDP address (default 127.0.0.1:3794)")
    p.add_argument(
        "--speed",
        type=kinds.real(0.0, SPEED_MAX, lo_open=True),
        default=1.0,
        help="simulation only: run the 20 Hz loop N times faster",
    )
    p.add_argument(
        "--controller", choices=("thesis", "predictive"), default="predictive", help="halt controller"
    )
    p.add_argument("--print-address", action="store_true", help='print {"bound": "HOST:PORT"} once listening')
    p.add_argument("--log", metavar="FILE", help="JSON log lines to FILE instead of stderr")
    p.add_argument("--log-level", default="info", choices=("debug", "info", "warning", "error"))
    p.add_argument(
        "--dropout",
        action="append",
        default=[],
        type=kinds.dropout,
        metavar="DEVICE@START+SECONDS",
        help="simulation only: a sensor (ir, dwt, compass) goes silent at START for SECONDS (repeatable)",
    )
    http = p.add_mutually_exclusive_group()
    http.add_argument(
        "--http", metavar="HOST:PORT", default=None, help="the live status page (default 127.0.0.1:8080)"
    )
    http.add_argument("--no-http", action="store_true", help="serve no status page")
    p.add_argument(
        "--peer",
        action="append",
        default=[],
        metavar="[judp://|opc://]HOST:PORT",
        help="a JAUS node manager to send heartbeats to, besides the config's [jaus] peers (repeatable)",
    )
    p.add_argument(
        "--foxglove", metavar="HOST:PORT", default=None, help="live Foxglove WebSocket (docs/foxglove.md)"
    )
    p.add_argument("--max-ticks", type=kinds.tick, default=None, help=argparse.SUPPRESS)


def _is_loopback(host: str) -> bool:
    """A loopback bind (the default) has no multicast."""
    import ipaddress

    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _real_hardware(config: ServiceConfig) -> Any:
    from ipd.hardware.facade import SerialConfig, SerialHardware

    ports = config.serial
    assert ports is not None
    try:
        return SerialHardware(SerialConfig(ports.compass, ports.sensor_board, ports.andros, config.profile))
    except OSError as exc:
        raise UsageError(f"cannot open the robot's serial ports: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """The steps of a service start, in the order their errors are reported: the config, the
    addresses, the robot, the controller, the log, the trace; then serve until stopped."""
    from ipd.core.profile import ANDROS
    from ipd.service.closed_loop import trace_header
    from ipd.service.controller import Controller
    from ipd.service.server import configure_logging

    config = _config(args)
    host, port, http_bind = _binds(args, config)
    profile = config.profile if config else ANDROS
    hardware, world = _hardware(args, config, profile)
    address, discovery, allow = _node(args, config, host)
    controller = Controller(
        profile, address, halt_controller=args.controller, discovery=discovery, allow=allow
    )
    log_file = _log_file(args)
    writer = configure_logging(log_file or sys.stderr, args.log_level)
    header = trace_header(
        profile,
        args.controller,
        address,
        virtual_time=config is None,
        discovery=discovery.to_json(),
        **({"allow": allow.to_json()} if allow is not None else {}),
        **world,
    )
    trace = _trace(args, config, header)
    try:
        return _serve(args, config, controller, hardware, world, trace, host, port, http_bind)
    finally:
        writer.close()
        if log_file:
            log_file.close()


def _config(args: argparse.Namespace) -> ServiceConfig | None:
    """A real robot's ``--config`` (None: the simulated one)."""
    if not args.config:
        return None
    try:
        config = load_config(args.config)
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    if config.serial is None:
        raise UsageError(f"{args.config}: a real robot needs [serial] compass, sensor_board and andros")
    return config


def _binds(args: argparse.Namespace, config: ServiceConfig | None) -> tuple[str, int, tuple[str, int] | None]:
    """The UDP (host, port) and the status page's (None with ``--no-http``)."""
    bind = args.bind or (config.bind if config else "127.0.0.1:3794")
    try:
        host, port = parse_host_port(bind)
    except ValueError as exc:
        raise UsageError(f"--bind: {exc}") from None
    if args.no_http:
        return host, port, None
    try:
        return host, port, parse_host_port(args.http or "127.0.0.1:8080")
    except ValueError as exc:
        raise UsageError(f"--http: {exc}") from None


def _hardware(
    args: argparse.Namespace, config: ServiceConfig | None, profile: Any
) -> tuple[Any, dict[str, Any]]:
    """The robot (the simulated world, or the serial ports of ``config``) and how the trace header
    describes it."""
    if config is None:
        from ipd.hardware.sim import make_world

        params = args.stairs
        direction = "ascend" if args.start == "bottom" else "descend"
        hardware = make_world(
            args.world,
            params,
            direction,
            profile=profile,
            seed=args.seed,
            disturbances=[d for _, d in args.dropout],
        )
        return hardware, {
            "hardware": "sim",
            "world": args.world,
            "stairs": {"rise_in": params.rise_in, "run_in": params.run_in, "steps": params.steps},
            "stair_heading_deg": params.heading_deg,
            "start": args.start,
            "seed": args.seed,
            "dropouts": [spec for spec, _ in args.dropout],
        }
    if args.dropout or args.speed != 1.0 or args.world != "kinematic":
        raise UsageError("--dropout, --speed and --world apply to the simulated world only")
    hardware = _real_hardware(config)
    assert config.serial is not None
    return hardware, {
        "hardware": "serial",
        "ports": {
            "compass": config.serial.compass,
            "sensor_board": config.serial.sensor_board,
            "andros": config.serial.andros,
        },
    }


def _node(args: argparse.Namespace, config: ServiceConfig | None, host: str) -> tuple[Any, Any, Any]:
    """The component's address, its discovery (peers, multicast off loopback) and allow list."""
    from ipd.service.discovery import DiscoveryConfig, Identity, parse_peers
    from ipd.service.node import IPD
    from jaus_codec import Address

    address = Address(
        config.subsystem if config else 1, config.node if config else 1, IPD, config.instance if config else 1
    )
    try:
        peers = (*(config.peers if config else ()), *parse_peers(args.peer))
    except ValueError as exc:
        raise UsageError(f"--peer: {exc}") from None
    discovery = DiscoveryConfig(
        identity=config.identity if config else Identity(),
        peers=peers,
        multicast=not _is_loopback(host),
    )
    return address, discovery, config.allow if config else None


def _log_file(args: argparse.Namespace) -> Any:
    """``--log FILE`` opened for appending (None: the log goes to stderr)."""
    if not args.log:
        return None
    try:
        return open(args.log, "a", encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"--log {args.log}: {exc.strerror}") from None


def _trace(args: argparse.Namespace, config: ServiceConfig | None, header: dict[str, Any]) -> Any:
    """The trace writer of ``--record`` (or the config's trace.path), opened once the service's
    sockets are bound; None when nothing is recorded."""
    from ipd.service.trace import DEFAULT_MAX_BYTES, TraceWriter, trace_parts

    record = args.record or (config.trace_path if config else None)
    if not record:
        return None
    max_bytes = args.trace_max_bytes or (config.trace_max_bytes if config else None) or DEFAULT_MAX_BYTES
    flag = "--record" if args.record else f"{args.config}: trace.path"
    output_file(record, TRACE_FORMATS, flag=flag)
    if not args.overwrite and (taken := [p for p in trace_parts(record) if p.exists()]):
        raise UsageError(
            f"{flag} {record}: {taken[-1]} exists (a trace of an earlier or a running service); "
            "give --overwrite to replace it, or another file"
        )
    try:
        return TraceWriter(
            record, header=header, max_bytes=max_bytes, overwrite=args.overwrite, deferred=True
        )
    except OSError as exc:
        raise UsageError(f"{flag} {record}: {exc.strerror}") from None


def _serve(
    args: argparse.Namespace,
    config: ServiceConfig | None,
    controller: Any,
    hardware: Any,
    world: dict[str, Any],
    trace: Any,
    host: str,
    port: int,
    http_bind: tuple[str, int] | None,
) -> int:
    """Run the service (the live Foxglove channels and the status page beside it) until stopped."""
    from ipd.observe.status_http import ServiceStatus, StatusBindError, StatusServer
    from ipd.service.server import Service, ServiceOptions, StartError

    options = ServiceOptions(
        host=host,
        port=port,
        virtual_time=config is None,
        speed=args.speed,
        print_address=args.print_address,
        max_ticks=args.max_ticks,
    )
    service = Service(controller, hardware, options, trace)
    if args.foxglove:  # the live channels of docs/foxglove.md, served off the tick
        from ipd.cli.export import foxglove_observer

        service.observers.append(foxglove_observer(args.foxglove, service, world))
    if http_bind is not None:  # a taken default port is a warning; a taken --http is an error
        service.http = StatusServer(ServiceStatus(service), *http_bind, required=args.http is not None)
    try:
        asyncio.run(service.run())
    except (StatusBindError, StartError) as exc:
        raise UsageError(str(exc)) from None
    return 0
