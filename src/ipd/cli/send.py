"""``ipd send``: an OCU client. It takes control of the component as needed, sends one command,
waits for the reply and prints it as JSON (one object a line; ``subscribe`` prints one a report).

Commands ask for ACK/NAK (header ack_nak = 1); the service echoes them back as ACK (accepted) or NAK
(refused), so the printed object says ``"accepted": true|false``. Exit code 0 when the command was
accepted or the query answered, 1 when refused or unanswered, 2 for a usage error.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from ipd.cli import UsageError
from ipd.core.stair_geometry import InvalidStairs, StairParams
from ipd.ocu.client import GPOS, IPD, PD, SUBSCRIBABLE, NoReply, OcuClient
from ipd.service.behaviours import set_aux_message, set_behavior_message, wrench_message

__all__ = ["GPOS", "IPD", "PD", "SUBSCRIBABLE", "NoReply", "OcuClient", "add_arguments", "run"]


# ------------------------------------------------------------------------------------------- the CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--to", default="127.0.0.1:3794", metavar="HOST:PORT", help="the service (default 127.0.0.1:3794)"
    )
    p.add_argument("--from", dest="source", default="2.1.40.1", metavar="S.N.C.I", help="our JAUS address")
    p.add_argument("--node", default="1.1.1", metavar="SUBSYSTEM.NODE.INSTANCE", help="the robot's node")
    p.add_argument("--authority", type=int, default=6, help="authority code for Request Component Control")
    p.add_argument("--framing", choices=("opc", "raw"), default="opc")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for a reply")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for n in ("set-behavior",):
        s = sub.add_parser(n, help="Set Behavior 1 (ascend) or 2 (descend)")
        s.add_argument("behavior", type=int)
        s.add_argument("--rise", type=int, required=True, help="rise of one step, inches (parameter 1)")
        s.add_argument("--run", type=int, required=True, help="run of one step, inches (parameter 2)")
        s.add_argument("--steps", type=int, required=True, help="number of steps (parameter 3)")
        s.add_argument("--heading", type=float, required=True, help="stair heading, degrees (parameter 5)")
    s = sub.add_parser("query-behavior", help="Query Behavior N -> Report Behavior N")
    s.add_argument("behavior", type=int)
    s = sub.add_parser(
        "set-aux", help="Set Auxiliary Actuators: front (aux 5) and/or rear (aux 6) track angle"
    )
    s.add_argument("--front-deg", type=float)
    s.add_argument("--rear-deg", type=float)
    s = sub.add_parser("wrench", help="Set Wrench Effort to the Primitive Driver (tele-operation)")
    s.add_argument("--linear", type=float, default=0.0, help="propulsive linear X, percent")
    s.add_argument("--turn", type=float, default=0.0, help="propulsive rotational Z, percent")
    s.add_argument(
        "--hold",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="keep the wrench alive this long (resent at 5 Hz), then send a stop; without it the IPD's "
        "tele-operation watchdog lets the wrench lapse after 1 s (profile teleop_timeout_s)",
    )
    for name, text in (
        ("query-aux", "Query Auxiliary Actuators"),
        ("query-pose", "Query Global Pose (to the Global Pose Sensor)"),
        ("query-status", "Query Component Status"),
        ("query-control", "Query Component Control"),
        ("query-authority", "Query Component Authority"),
        ("standby", "Standby"),
        ("resume", "Resume"),
        ("reset", "Reset"),
        ("shutdown", "Shutdown"),
        ("emergency", "Set Emergency (needs no control)"),
        ("clear-emergency", "Clear Emergency"),
        ("request-control", "Request Component Control"),
        ("release-control", "Release Component Control"),
    ):
        s = sub.add_parser(name, help=text)
        if name in ("query-status", "query-control", "query-authority", "request-control", "release-control"):
            s.add_argument("--component", type=int, default=IPD, help="component ID (default 99)")
    s = sub.add_parser("set-authority", help="Set Component Authority")
    s.add_argument("code", type=int)
    s = sub.add_parser("subscribe", help="Create Service Connection and print the reports")
    s.add_argument("what", choices=sorted(SUBSCRIBABLE))
    s.add_argument("--rate", type=float, required=True, help="reports per second")
    s.add_argument("--count", type=int, default=None, help="stop after this many reports")
    s.add_argument("--duration", type=float, default=None, help="stop after this many seconds")


def _print(obj: dict[str, Any]) -> None:
    print(json.dumps(obj), flush=True)


def run(args: argparse.Namespace) -> int:
    import jaus_codec as jc
    from ipd.service.config import parse_host_port
    from ipd.service.node import parse_address

    try:
        host, port = parse_host_port(args.to)
        source = parse_address(args.source)
        node = tuple(int(x) for x in args.node.split("."))
        if len(node) != 3 or not all(0 <= v <= 255 for v in node):
            raise ValueError(f"--node wants SUBSYSTEM.NODE.INSTANCE, got {args.node!r}")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not 0 <= args.authority <= 255:
        raise UsageError("--authority must be 0..255")
    try:
        with OcuClient((host, port), source, node, args.authority, args.framing, args.timeout) as ocu:  # type: ignore[arg-type]
            return _dispatch(ocu, jc, args)
    except NoReply as exc:
        _print({"error": str(exc)})
        return 1
    except OSError as exc:
        _print({"error": f"network: {exc.strerror or exc}"})
        return 1


def _dispatch(ocu: OcuClient, jc: Any, args: argparse.Namespace) -> int:
    c = args.command
    simple = {
        "standby": jc.Standby(),
        "resume": jc.Resume(),
        "reset": jc.Reset(),
        "clear-emergency": jc.ClearEmergency(),
    }
    if c in simple:
        return _result(ocu.command(simple[c], IPD))
    if c == "emergency":
        return _result(ocu.command(jc.SetEmergency(emergency_code=1), IPD, take_control=False))
    if c == "shutdown":
        return _result(ocu.command(jc.Shutdown(), IPD))
    if c == "set-behavior":
        if args.behavior < 1 or args.behavior > 8:
            raise UsageError("behaviour must be 1..8")
        try:
            stairs = StairParams.checked(args.rise, args.run, args.steps, args.heading, whole_inches=True)
        except InvalidStairs as exc:
            raise UsageError(str(exc)) from None
        return _result(ocu.command(set_behavior_message(args.behavior, stairs), IPD))
    if c == "query-behavior":
        if args.behavior < 1 or args.behavior > 8:
            raise UsageError("behaviour must be 1..8")
        return _answer(ocu.query(jc.QueryBehavior(behavior=args.behavior), IPD, jc.ReportBehavior))
    if c == "set-aux":
        if args.front_deg is None and args.rear_deg is None:
            raise UsageError("set-aux needs --front-deg and/or --rear-deg")
        return _result(ocu.command(set_aux_message(args.front_deg, args.rear_deg), IPD))
    if c == "wrench":
        message = wrench_message(args.linear, args.turn)
        if args.hold < 0:
            raise UsageError("--hold must not be negative")
        result = ocu.command(message, PD)
        deadline = time.monotonic() + args.hold
        while args.hold and result.get("accepted") and time.monotonic() < deadline:
            time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
            result = ocu.command(message, PD)
        if args.hold:
            ocu.command(wrench_message(0.0, 0.0), PD)
        return _result(result)
    if c == "query-aux":
        return _answer(ocu.query(jc.QueryAuxiliaryActuators(), IPD, jc.ReportAuxiliaryActuators))
    if c == "query-pose":
        return _answer(ocu.query(jc.QueryGlobalPose(), GPOS, jc.ReportGlobalPose))
    if c == "query-status":
        return _answer(ocu.query(jc.QueryComponentStatus(), args.component, jc.ReportComponentStatus))
    if c == "query-control":
        return _answer(ocu.query(jc.QueryComponentControl(), args.component, jc.ReportComponentControl))
    if c == "query-authority":
        return _answer(ocu.query(jc.QueryComponentAuthority(), args.component, jc.ReportComponentAuthority))
    if c == "request-control":
        result = ocu.request_control(args.component)
        _print(result)
        return 0 if result["granted"] else 1
    if c == "release-control":
        ocu.release_control(args.component)
        _print({"message": "ReleaseComponentControl", "sent": True})
        return 0
    if c == "set-authority":
        if not 0 <= args.code <= 255:
            raise UsageError("authority code must be 0..255")
        return _result(ocu.command(jc.SetComponentAuthority(authority_code=args.code), IPD))
    if c == "subscribe":
        if not args.rate > 0:
            raise UsageError("--rate must be positive")
        component, instance, confirm = ocu.subscribe(args.what, args.rate)
        _print(confirm)
        if confirm["fields"].get("response_code", 0) != 0:
            return 1
        code = SUBSCRIBABLE[args.what][1]
        try:
            for report in ocu.reports(code, args.count, args.duration):
                _print(report)
        except KeyboardInterrupt:
            pass
        finally:
            ocu.send(jc.TerminateServiceConnection(command_code=code, instance_id=instance), component)
        return 0
    raise UsageError(f"unknown command {c!r}")  # pragma: no cover - argparse guards this


def _result(result: dict[str, Any]) -> int:
    _print(result)
    return 0 if result.get("accepted") else 1


def _answer(reply: dict[str, Any]) -> int:
    _print(reply)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(1)
