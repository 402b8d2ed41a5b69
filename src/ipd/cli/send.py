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
from ipd.cli import args as kinds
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
    p.add_argument(
        "--authority", type=kinds.byte, default=6, help="authority code for Request Component Control"
    )
    p.add_argument("--framing", choices=("opc", "raw"), default="opc")
    p.add_argument(
        "--http",
        default="127.0.0.1:8080",
        metavar="HOST:PORT",
        help="the service's status page, where a refusal's reason is read (default 127.0.0.1:8080)",
    )
    p.add_argument("--timeout", type=kinds.duration_s, default=2.0, help="seconds to wait for a reply")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for n in ("set-behavior",):
        s = sub.add_parser(n, help="Set Behavior 1 (ascend) or 2 (descend)")
        s.add_argument("behavior", type=kinds.behavior)
        s.add_argument(
            "--rise", type=kinds.uint32, required=True, help="rise of one step, inches (parameter 1)"
        )
        s.add_argument(
            "--run", type=kinds.uint32, required=True, help="run of one step, inches (parameter 2)"
        )
        s.add_argument("--steps", type=kinds.uint32, required=True, help="number of steps (parameter 3)")
        s.add_argument(
            "--heading", type=kinds.float32, required=True, help="stair heading, degrees (parameter 5)"
        )
    s = sub.add_parser("query-behavior", help="Query Behavior N -> Report Behavior N")
    s.add_argument("behavior", type=kinds.behavior)
    s = sub.add_parser(
        "set-aux", help="Set Auxiliary Actuators: front (aux 5) and/or rear (aux 6) track angle"
    )
    s.add_argument("--front-deg", type=kinds.flipper_deg)
    s.add_argument("--rear-deg", type=kinds.flipper_deg)
    s = sub.add_parser("wrench", help="Set Wrench Effort to the Primitive Driver (tele-operation)")
    s.add_argument("--linear", type=kinds.percent, default=0.0, help="propulsive linear X, percent")
    s.add_argument("--turn", type=kinds.percent, default=0.0, help="propulsive rotational Z, percent")
    s.add_argument(
        "--hold",
        type=kinds.non_negative,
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
            s.add_argument("--component", type=kinds.byte, default=IPD, help="component ID (default 99)")
    s = sub.add_parser("set-authority", help="Set Component Authority")
    s.add_argument("code", type=kinds.byte)
    s = sub.add_parser("subscribe", help="Create Service Connection and print the reports")
    s.add_argument("what", choices=sorted(SUBSCRIBABLE))
    s.add_argument("--rate", type=kinds.report_rate_hz, required=True, help="reports per second")
    s.add_argument("--count", type=kinds.count, default=None, help="stop after this many reports")
    s.add_argument("--duration", type=kinds.duration_s, default=None, help="stop after this many seconds")


def _print(obj: dict[str, Any]) -> None:
    print(json.dumps(obj, allow_nan=False, default=str), flush=True)


def run(args: argparse.Namespace) -> int:
    import jaus_codec as jc
    from ipd.service.hostport import parse_host_port
    from ipd.service.node import parse_address

    try:
        host, port = parse_host_port(args.to)
        source = parse_address(args.source)
        node = tuple(int(x) for x in args.node.split("."))
        if len(node) != 3 or not all(0 <= v <= 255 for v in node):
            raise ValueError(f"--node wants SUBSYSTEM.NODE.INSTANCE, got {args.node!r}")
        h_host, h_port = parse_host_port(args.http)
        _SOURCE[0], _TO[0] = str(source), (host, port)
        _STATUS_URL[0] = f"http://{f'[{h_host}]' if ':' in h_host else h_host}:{h_port}/status"
    except ValueError as exc:
        raise UsageError(str(exc)) from None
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
        stairs = kinds.stair_params(args.rise, args.run, args.steps, args.heading, whole_inches=True)
        return _result(ocu.command(set_behavior_message(args.behavior, stairs), IPD))
    if c == "query-behavior":
        return _answer(ocu.query(jc.QueryBehavior(behavior=args.behavior), IPD, jc.ReportBehavior))
    if c == "set-aux":
        if args.front_deg is None and args.rear_deg is None:
            raise UsageError("set-aux needs --front-deg and/or --rear-deg")
        return _result(ocu.command(set_aux_message(args.front_deg, args.rear_deg), IPD))
    if c == "wrench":
        message = wrench_message(args.linear, args.turn)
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
        return _result(ocu.command(jc.SetComponentAuthority(authority_code=args.code), IPD))
    if c == "subscribe":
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
    if result.get("accepted") is False and "reason" not in result and _STATUS_URL[0]:
        reason = refusal_reason(_STATUS_URL[0], result["message"], _SOURCE[0], _TO[0])
        if reason is not None:
            result["reason"] = reason
    _print(result)
    return 0 if result.get("accepted") else 1


# The service's /status, where a NAK's reason is (RA 3.3's ACK/NAK has no field for one); set by run().
_STATUS_URL: list[str | None] = [None]
_SOURCE: list[str | None] = [None]  # our JAUS address, to know the refusal is ours
_TO: list[tuple[str, int] | None] = [None]  # the service's address, to know the page is its


def refusal_reason(
    url: str, message: str, source: str | None = None, to: tuple[str, int] | None = None
) -> str | None:
    """The reason the service gave for refusing ``message`` (``/status`` ``last_refusal``), or None
    when the status page cannot be read, is another service's (its ``jaus_bound`` is not ``to``),
    or its last refusal is of another message or another OCU."""
    import urllib.request

    from ipd.service.hostport import parse_host_port

    try:
        with urllib.request.urlopen(url, timeout=2.0) as reply:
            page = json.loads(reply.read())
        refusal = page.get("last_refusal") or {}
        if to is not None:
            host, port = parse_host_port(str(page.get("jaus_bound")))
            if port != to[1] or host not in (to[0], "0.0.0.0", "::"):
                return None
    except (OSError, ValueError, AttributeError):
        return None
    ours = source is None or refusal.get("source") in (None, source)
    return refusal.get("reason") if refusal.get("message") == message and ours else None


def _answer(reply: dict[str, Any]) -> int:
    _print(reply)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(1)
