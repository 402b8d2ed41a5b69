"""The operator's side of the JAUS link: one UDP socket and one JAUS address, used by ``ipd send``,
``ipd ocu`` and the tests. It takes control as needed, sends, and waits for the reply."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator
from typing import Any

import jaus_codec as jc
from ipd.service.behaviours import BEHAVIOURS
from ipd.service.endpoint import ACK, ACK_NAK_REQUIRED, NAK
from ipd.service.node import GLOBAL_POSE_SENSOR as GPOS
from ipd.service.node import IPD
from ipd.service.node import PRIMITIVE_DRIVER as PD

__all__ = ["ACK", "ACK_NAK_REQUIRED", "GPOS", "IPD", "NAK", "PD", "SUBSCRIBABLE", "NoReply", "OcuClient"]

# ``subscribe`` names -> (component, inform message code): each behaviour's report, pose and status.
SUBSCRIBABLE: dict[str, tuple[int, int]] = {
    **{b.subscription: (IPD, b.report_code) for b in BEHAVIOURS},
    "pose": (GPOS, jc.ReportGlobalPose.COMMAND_CODE),
    "status": (IPD, jc.ReportComponentStatus.COMMAND_CODE),
}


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
