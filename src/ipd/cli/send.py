"""``ipd send``: an OCU client. It takes control of the component as needed, sends one command,
waits for the reply and prints it as JSON (one object a line; ``subscribe`` prints one a report).

Commands ask for ACK/NAK (header ack_nak = 1); the service echoes them back as ACK (accepted) or NAK
(refused), so the printed object says ``"accepted": true|false``. Exit code 0 when the command was
accepted or the query answered, 1 when refused or unanswered, 2 for a usage error.
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from ipd.cli import UsageError

IPD, PD, GPOS = 99, 33, 38
SUBSCRIBABLE = {
    "behavior1": (IPD, 0x5FF2),
    "behavior2": (IPD, 0x5FF3),
    "aux": (IPD, 0x5FF1),
    "pose": (GPOS, 0x4402),
    "status": (IPD, 0x4002),
}
ACK_NAK_REQUIRED, NAK, ACK = 1, 2, 3


class NoReply(Exception):
    """The service did not answer in time."""


class OcuClient:
    """One UDP socket, one JAUS address: the operator's side of the link."""

    def __init__(
        self,
        to: tuple[str, int],
        source: Any = None,
        node: tuple[int, int, int] = (1, 1, 1),
        authority: int = 6,
        framing: str = "opc",
        timeout: float = 2.0,
    ) -> None:
        import jaus_codec as jc
        from jaus_codec import jsonform

        self.jc = jc
        self.jsonform = jsonform
        self.to = to
        self.source = source or jc.Address(2, 1, 40, 1)  # a System Commander (RA 3.3 ID 40)
        self.node = node
        self.authority = authority
        self.framing = framing
        self.timeout = timeout
        self.sock = socket.socket(socket.AF_INET6 if ":" in to[0] else socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("", 0))
        self._sequence = 0

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> OcuClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def address(self, component: int) -> Any:
        s, n, i = self.node
        return self.jc.Address(s, n, component, i)

    # -- wire ----------------------------------------------------------------------------------------
    def send(self, message: Any, component: int, ack: bool = False) -> None:
        self._sequence = (self._sequence + 1) & 0xFFFF
        data = self.jc.encode(
            message,
            destination=self.address(component),
            source=self.source,
            ack_nak=ACK_NAK_REQUIRED if ack else 0,
            sequence_number=self._sequence,
        )
        self.send_raw(b"JAUS01.0" + data if self.framing == "opc" else data)

    def send_raw(self, datagram: bytes) -> None:
        self.sock.sendto(datagram, self.to)

    def receive(self, timeout: float | None = None) -> tuple[Any, Any] | None:
        """The next JAUS message addressed to us, or None at the timeout."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.sock.settimeout(left)
            try:
                datagram, _ = self.sock.recvfrom(65535)
            except TimeoutError:
                return None
            if datagram.startswith(b"JAUS01.0"):
                datagram = datagram[8:]
            try:
                header, message = self.jc.decode(datagram)
            except self.jc.DecodeError:
                continue
            if header.destination == self.source:
                return header, message

    def await_reply(
        self, accept: Callable[[Any, Any], bool], timeout: float | None = None
    ) -> tuple[Any, Any]:
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while (left := deadline - time.monotonic()) > 0:
            got = self.receive(left)
            if got is not None and accept(*got):
                return got
        raise NoReply(f"no reply from {self.to[0]}:{self.to[1]} within {self.timeout:g} s")

    # -- conversations -------------------------------------------------------------------------------
    def request_control(self, component: int) -> dict[str, Any]:
        jc = self.jc
        self.send(jc.RequestComponentControl(authority_code=self.authority), component)
        header, message = self.await_reply(
            lambda h, m: (
                isinstance(m, (jc.ConfirmComponentControl, jc.RejectComponentControl))
                and h.source.component == component
            )
        )
        granted = isinstance(message, jc.ConfirmComponentControl) and message.response_code == 0
        return {"granted": granted, "reply": self.jsonform.to_json(header, message)}

    def release_control(self, component: int) -> None:
        self.send(self.jc.ReleaseComponentControl(), component)

    def command(self, message: Any, component: int, take_control: bool = True) -> dict[str, Any]:
        """Take control (if asked), send ``message`` with ACK/NAK requested, wait for the echo."""
        out: dict[str, Any] = {"message": type(message).__name__}
        if take_control:
            control = self.request_control(component)
            if not control["granted"]:
                out.update(accepted=False, reason="control refused", control=control["reply"])
                return out
        self.send(message, component, ack=True)
        code = message.command_code_of()
        header, _ = self.await_reply(
            lambda h, m: (
                h.command_code == code and h.ack_nak in (ACK, NAK) and h.source.component == component
            )
        )
        out["accepted"] = header.ack_nak == ACK
        return out

    def query(self, message: Any, component: int, reply_type: type) -> dict[str, Any]:
        self.send(message, component)
        header, reply = self.await_reply(
            lambda h, m: isinstance(m, reply_type) and h.source.component == component
        )
        return self.jsonform.to_json(header, reply)

    def subscribe(self, what: str, rate_hz: float) -> tuple[int, int, dict[str, Any]]:
        jc = self.jc
        component, code = SUBSCRIBABLE[what]
        self.send(
            jc.CreateServiceConnection(
                command_code=code, periodic_update_rate_hz=rate_hz, presence_vector=0xFFFF
            ),
            component,
        )
        header, reply = self.await_reply(
            lambda h, m: isinstance(m, jc.ConfirmServiceConnection) and m.command_code == code
        )
        return component, reply.instance_id, self.jsonform.to_json(header, reply)

    def reports(self, code: int, count: int | None, duration: float | None) -> Iterator[dict[str, Any]]:
        end = None if duration is None else time.monotonic() + duration
        n = 0
        while (count is None or n < count) and (end is None or time.monotonic() < end):
            left = self.timeout if end is None else max(0.0, min(self.timeout, end - time.monotonic()))
            got = self.receive(left)
            if got is None:
                if end is None:
                    raise NoReply(f"no report within {self.timeout:g} s")
                continue
            header, message = got
            if header.command_code == code and header.service_connection:
                n += 1
                yield self.jsonform.to_json(header, message)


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
    from ipd.config import parse_host_port
    from ipd.node import parse_address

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
        for name in ("rise", "run", "steps"):
            if getattr(args, name) < 0:
                raise UsageError(f"--{name} must not be negative")
        message = jc.SetBehavior(
            behavior=args.behavior,
            presence_vector=0b10111,
            parameter_1=args.rise,
            parameter_2=args.run,
            parameter_3=args.steps,
            parameter_5=args.heading,
        )
        return _result(ocu.command(message, IPD))
    if c == "query-behavior":
        if args.behavior < 1 or args.behavior > 8:
            raise UsageError("behaviour must be 1..8")
        return _answer(ocu.query(jc.QueryBehavior(behavior=args.behavior), IPD, jc.ReportBehavior))
    if c == "set-aux":
        if args.front_deg is None and args.rear_deg is None:
            raise UsageError("set-aux needs --front-deg and/or --rear-deg")
        pv, values = 0, {}
        if args.front_deg is not None:
            pv |= 1 << 4
            values["aux_actuator_5"] = math.radians(args.front_deg)
        if args.rear_deg is not None:
            pv |= 1 << 5
            values["aux_actuator_6"] = math.radians(args.rear_deg)
        return _result(ocu.command(jc.SetAuxiliaryActuators(presence_vector=pv, **values), IPD))
    if c == "wrench":
        message = jc.SetWrenchEffort(
            presence_vector=0b100001, propulsive_linear_x=args.linear, propulsive_rotational_z=args.turn
        )
        if args.hold < 0:
            raise UsageError("--hold must not be negative")
        result = ocu.command(message, PD)
        deadline = time.monotonic() + args.hold
        while args.hold and result.get("accepted") and time.monotonic() < deadline:
            time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
            result = ocu.command(message, PD)
        if args.hold:
            stop = jc.SetWrenchEffort(
                presence_vector=0b100001, propulsive_linear_x=0.0, propulsive_rotational_z=0.0
            )
            ocu.command(stop, PD)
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
