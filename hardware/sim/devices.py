"""The simulated world behind pseudo-terminals: a TCM2, a sensor board and an Andros link (issue 4).

The real serial drivers of issue 3 open the slave ends; this side plays the devices on the master
ends, in real time at the profile's tick: every tick it reads the robot's sensors and writes one
TCM2 sentence (PNI standard, thesis 2.3.3) and one sensor-board frame, and it decodes the control
frames arriving on the Andros link and hands the latest to the robot (which then samples it at 5 Hz
and acts 0.2 s late, as ever). A device in a dropout writes nothing. Input it cannot decode is
counted and dropped by the drivers' own decoders.
"""

from __future__ import annotations

import contextlib
import os
import time
import tty
from dataclasses import dataclass, field

from ipd.core.calibration import volts_to_adc
from ipd.core.frames import SensorFrame
from ipd.hardware.andros_link import LinkDecoder
from ipd.hardware.compass import format_standard
from ipd.hardware.sensor_board import encode_frame
from ipd.hardware.sim.world import SimulatedRobot


@dataclass
class _Pty:
    master: int
    slave: int
    path: str

    @classmethod
    def open(cls) -> _Pty:
        master, slave = os.openpty()
        tty.setraw(slave)  # the drivers expect bytes, not a line discipline's idea of them
        os.set_blocking(master, False)
        return cls(master, slave, os.ttyname(slave))

    def write(self, data: bytes) -> bool:
        try:
            os.write(self.master, data)
            return True
        except (BlockingIOError, OSError):  # nobody reading: the device's buffer is full, drop it
            return False

    def read(self) -> bytes:
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


@dataclass
class SimDevices:
    """The three devices of one ``SimulatedRobot`` on three ptys."""

    robot: SimulatedRobot
    compass: _Pty = field(default_factory=_Pty.open)
    sensor_board: _Pty = field(default_factory=_Pty.open)
    andros_link: _Pty = field(default_factory=_Pty.open)
    link_decoder: LinkDecoder = field(default_factory=LinkDecoder)
    seq: int = 0
    commands: int = 0

    def paths(self) -> dict[str, str]:
        return {
            "compass": self.compass.path,
            "sensor_board": self.sensor_board.path,
            "andros_link": self.andros_link.path,
        }

    def step(self, t: float) -> SensorFrame:
        """One tick at virtual time ``t``: commands in, physics, sensor bytes out."""
        self.compass.read()  # the driver's start commands ("h", "sdo=t", "go", ...): always streaming
        frames = self.link_decoder.feed(self.andros_link.read())
        if frames:
            self.commands += len(frames)
            self.robot.write(frames[-1][1], t)
        frame = self.robot.read(t)
        if frame.compass_fresh and frame.heading_deg is not None:
            self.compass.write(
                format_standard(frame.heading_deg, frame.pitch_deg or 0.0, frame.roll_deg or 0.0)
            )
        if frame.ir_fresh and frame.dwt_fresh:
            p = self.robot.profile
            self.sensor_board.write(
                encode_frame(
                    self.seq,
                    frame.ir_front_adc or 0,
                    frame.ir_rear_adc or 0,
                    volts_to_adc(frame.dwt_front_v or 0.0, p.dwt_front.vref),
                    volts_to_adc(frame.dwt_rear_v or 0.0, p.dwt_rear.vref),
                )
            )
            self.seq = (self.seq + 1) & 0xFF
        return frame

    def serve(self, stop: list[bool], clock=time.monotonic, sleep=time.sleep) -> int:
        """Run in real time until ``stop[0]`` is set; returns the number of ticks served."""
        tick = self.robot.profile.tick_s
        hz = self.robot.profile.tick_hz
        t0 = clock()
        k = 0
        while not stop[0]:
            self.step(k / hz)
            k += 1
            delay = t0 + k * tick - clock()
            if delay > 0:
                sleep(delay)
        return k

    def close(self) -> None:
        for p in (self.compass, self.sensor_board, self.andros_link):
            p.close()
        self.robot.close()
