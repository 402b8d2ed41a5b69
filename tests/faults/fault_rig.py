"""Rigs for the fault-injection tests (issue 8): the whole controller, in virtual time, with faults.

``ClimbRig`` drives ``Controller`` through the real ``TickLoop.tick`` on any ``Hardware``,
writes the real trace (``TraceWriter``) and the real log lines (``configure_logging`` +
``log_event``), and plays an OCU that sends datagrams. ``SerialWorld`` is a ``Hardware`` made of
``SerialHardware`` over real ptys, with a ``SimulatedRobot`` playing the devices on the master
ends (the encoders of the drivers: ``format_standard``, ``encode_frame``, ``LinkDecoder``). Each
pty is reached through a symlink, so a device can vanish (pty closed) and come back at the same
path, as a USB serial adapter does when it is re-plugged.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import select
import tty
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import structlog

import jaus_codec as jc
from ipd.core.calibration import volts_to_adc
from ipd.core.frames import STOP
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.andros_link import LinkDecoder
from ipd.hardware.compass import format_standard
from ipd.hardware.facade import SerialConfig, SerialHardware
from ipd.hardware.sensor_board import encode_frame
from ipd.hardware.sim import SimulatedRobot
from ipd.service.controller import Controller, Inbound
from ipd.service.server import configure_logging, log_event
from ipd.service.tickloop import TickLoop
from ipd.service.trace import TraceWriter, read_trace

OCU = jc.Address(2, 1, 40, 1)
OCU_LOW = jc.Address(3, 1, 40, 1)  # a second OCU of lower authority
IPD = jc.Address(1, 1, 99, 1)
PEER, PEER_LOW = "127.0.0.1:4000", "127.0.0.1:4001"
STAIRS = StairParams(7, 11, 4, 0.0)  # short: a whole ascent is ~1000 ticks
WAIT_S = 2.0  # liveness bound on a pty delivering a write (never reached; not a speed assert)


def set_behavior(n: int = 1, params: StairParams = STAIRS) -> jc.Message:
    return jc.SetBehavior(
        behavior=n,
        presence_vector=0b10111,
        parameter_1=int(params.rise_in),
        parameter_2=int(params.run_in),
        parameter_3=params.steps,
        parameter_5=params.heading_deg,
    )


class Ocu:
    """An OCU's side of the datagrams: numbered, encoded, ack-requested commands."""

    def __init__(self, address: jc.Address = OCU, peer: str = PEER) -> None:
        self.address, self.peer = address, peer
        self.sequence = 0

    def datagram(self, message: jc.Message, to: jc.Address = IPD, ack: int = 1) -> Inbound:
        self.sequence = (self.sequence + 1) & 0xFFFF
        data = jc.encode(
            message, destination=to, source=self.address, ack_nak=ack, sequence_number=self.sequence
        )
        return Inbound(0.0, data, self.peer, "opc")


def replies(result: Any, peer: str | None = None) -> list[tuple[jc.Header, jc.Message]]:
    return [jc.decode(o.data) for o in result.outbox if peer is None or o.peer == peer]


class ClimbRig:
    """Controller + TickLoop on ``hardware`` in virtual time, with the trace and log of the service."""

    def __init__(self, tmp: Path, hardware: Any, robot: SimulatedRobot) -> None:
        self.hardware, self.robot = hardware, robot
        self.controller = Controller(ANDROS)
        self.trace_path = tmp / "trace.jsonl"
        self.trace = TraceWriter(self.trace_path, header={"profile": "andros", "tick_s": ANDROS.tick_s})
        self.log_stream = io.StringIO()
        self.log_writer = configure_logging(self.log_stream)
        self.pending: list[Inbound] = []
        self.frames: list[Any] = []  # the frame each tick read, beside its result
        self.loop = TickLoop(
            self.controller,
            self,
            tick_s=ANDROS.tick_s,
            virtual_time=True,
            drain=self._drain,
            record=self.trace.write,
            log=log_event,
        )
        self.results: list[Any] = []
        self.events = 0
        self.ocu = Ocu()

    # The Hardware interface, passed through (so the rig sees each tick's frame).
    def read(self, t: float) -> Any:
        frame = self.hardware.read(t)
        self.frames.append(frame)
        return frame

    def write(self, command: Any, t: float) -> None:
        self.hardware.write(command, t)

    def _drain(self) -> list[Inbound]:
        out, self.pending = self.pending, []
        return out

    @property
    def k(self) -> int:
        return self.loop.k

    @property
    def state(self) -> str:
        return self.controller.state

    def tick(self, *inbox: Inbound) -> Any:
        t = self.loop.k * ANDROS.tick_s
        self.pending += [Inbound(t, i.data, i.peer, i.framing) for i in inbox]
        result = self.loop.tick(t)
        self.results.append(result)
        self.events += len(result.record["events"])
        return result

    def ticks(self, n: int, make_inbox: Callable[[int], Iterable[Inbound]] | None = None) -> list[Any]:
        return [self.tick(*(make_inbox(self.k) if make_inbox else ())) for _ in range(n)]

    def start_climb(self, n: int = 1, params: StairParams = STAIRS) -> None:
        """Ready, control (authority 6), Set Behavior n: the climb is under way."""
        self.ticks(2)
        self.tick(self.ocu.datagram(jc.RequestComponentControl(authority_code=6), ack=0))
        self.tick(self.ocu.datagram(set_behavior(n, params)))
        assert self.state == f"Ready_Executing_Behavior{n}"

    def until_idle(self, limit: int = 6000, make_inbox=None) -> Any:
        """Tick until the behaviour completes (or ``limit`` ticks); the controller's last result."""
        for _ in range(limit):
            self.tick(*(make_inbox(self.k) if make_inbox else ()))
            if self.controller.lifecycle.idle or self.state == "Failure":
                break
        return self.controller.last_result

    def first(self, predicate: Callable[[Any], bool], start: int = 0) -> int | None:
        """The index of the first tick from ``start`` whose result satisfies ``predicate``."""
        return next((i for i in range(start, len(self.results)) if predicate(self.results[i])), None)

    def close(self) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        """Close trace and log; (trace tick lines, log lines), after checking that none was lost."""
        self.trace.close()
        self.log_writer.close()
        structlog.reset_defaults()
        with contextlib.suppress(Exception):
            self.hardware.close()
        ticks = [line for line in read_trace(self.trace_path) if line["kind"] == "tick"]
        logs = [json.loads(line) for line in self.log_stream.getvalue().splitlines() if line.strip()]
        assert [line["tick"] for line in ticks] == list(range(self.loop.k)), "a trace line is missing"
        assert self.log_writer.dropped == 0 and len(logs) == self.events, "a log line is missing"
        assert sum(len(line["events"]) for line in ticks) == self.events
        return ticks, logs

    def climbed_correctly(self, params: StairParams = STAIRS) -> bool:
        truth = self.robot.truth
        result = self.controller.last_result or {}
        return (
            result.get("result") == "SUCCESS"
            and result.get("steps") == params.steps
            and truth.left_stairs
            and not truth.hazards
        )


def failure_events(ticks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [e for line in ticks for e in line["events"] if e["event"] == "failure"]


# ------------------------------------------------------------------------------- serial devices
class PtyDevice:
    """The device end of a pty at a stable path (a symlink), able to vanish and come back."""

    def __init__(self, link: Path) -> None:
        self.link = link
        self.master = self.slave = -1
        self.gone = True
        self.come_back()

    def come_back(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        tmp = self.link.with_suffix(".new")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        tmp.symlink_to(os.ttyname(self.slave))
        tmp.replace(self.link)
        self.gone = False

    def vanish(self) -> None:
        """The device is unplugged: its pty closes under the driver."""
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self.gone = True

    def write(self, data: bytes) -> None:
        if self.gone or not data:
            return
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self.master, data)
        select.select([self.slave], [], [], WAIT_S)  # delivered to the driver's side before the tick reads

    def read(self, wait: bool = False) -> bytes:
        if self.gone:
            return b""
        if wait:
            select.select([self.master], [], [], WAIT_S)
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""


BoardValues = tuple[int, int, int, int]  # ir_front, ir_rear, dwt_front, dwt_rear (TLC545 counts)


class SerialWorld:
    """``SerialHardware`` over ptys, the simulated robot playing the three devices.

    ``compass_filter(k, sentence) -> bytes`` and ``board_filter(k, values) -> bytes | values`` let
    a test corrupt, silence or replace what a device sends on tick ``k``.
    """

    def __init__(self, tmp: Path, robot: SimulatedRobot) -> None:
        self.robot = robot
        self.compass = PtyDevice(tmp / "compass")
        self.board = PtyDevice(tmp / "sensor_board")
        self.andros = PtyDevice(tmp / "andros")
        self.hw = SerialHardware(
            SerialConfig(str(self.compass.link), str(self.board.link), str(self.andros.link))
        )
        self.link_decoder = LinkDecoder()
        self.compass_filter: Callable[[int, bytes], bytes] | None = None
        self.board_filter: Callable[[int, BoardValues], BoardValues | bytes] | None = None
        self.k = 0
        self.seq = 0
        self._sent = 0

    def read(self, t: float):
        frames = self.link_decoder.feed(self.andros.read())
        if frames:
            self.robot.write(frames[-1][1], t)
        frame = self.robot.read(t)
        if frame.compass_fresh and frame.heading_deg is not None:
            sentence = format_standard(frame.heading_deg, frame.pitch_deg or 0.0, frame.roll_deg or 0.0)
            self.compass.write(self.compass_filter(self.k, sentence) if self.compass_filter else sentence)
        if frame.ir_fresh and frame.dwt_fresh:
            p = self.robot.profile
            values: BoardValues = (
                frame.ir_front_adc or 0,
                frame.ir_rear_adc or 0,
                volts_to_adc(frame.dwt_front_v or 0.0, p.dwt_front.vref),
                volts_to_adc(frame.dwt_rear_v or 0.0, p.dwt_rear.vref),
            )
            out = self.board_filter(self.k, values) if self.board_filter else values
            self.board.write(out if isinstance(out, bytes) else encode_frame(self.seq, *out))
            self.seq = (self.seq + 1) & 0xFF
        self.k += 1
        return self.hw.read(t)

    def write(self, command, t: float) -> None:
        self.hw.write(command, t)
        andros = self.hw.andros
        if andros is not None and andros.sent > self._sent:  # a frame went out: let it arrive
            self._sent = andros.sent
            if not self.andros.gone:
                select.select([self.andros.master], [], [], WAIT_S)

    def close(self) -> None:
        self.hw.close()
        for dev in (self.compass, self.board, self.andros):
            dev.vanish()


def is_stop(result: Any) -> bool:
    return result.command == STOP
