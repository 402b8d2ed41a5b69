"""A non-blocking serial port for the 20 Hz tick: read whatever bytes are waiting, never wait.

Shared by the compass, sensor board and Andros link drivers. A device that disappears (the port
closed, unplugged, the pty gone) is reported once as a fault and the port stays closed; nothing is
raised into the tick.
"""

from __future__ import annotations

import contextlib

import serial


class NonBlockingPort:
    """A pyserial port opened with ``timeout=0`` (reads return at once) and ``write_timeout=0``."""

    def __init__(self, path: str, baudrate: int, max_read: int = 4096) -> None:
        self.path = path
        self.baudrate = baudrate
        self.max_read = max_read
        self.closed_fault = False
        self._port: serial.Serial | None = serial.Serial(path, baudrate=baudrate, timeout=0, write_timeout=0)

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def read_available(self) -> bytes:
        """Bytes waiting now (possibly none); b"" and a closed-port fault if the device is gone."""
        if self._port is None:
            return b""
        try:
            waiting = self._port.in_waiting
            return self._port.read(min(max(waiting, 1), self.max_read))
        except (serial.SerialException, OSError, TypeError, ValueError):
            # TypeError/ValueError: pyserial's fd handling after the other end vanished.
            self._lost()
            return b""

    def write(self, data: bytes) -> bool:
        """Queue ``data``; False (and a closed-port fault) if the device is gone or the buffer is full."""
        if self._port is None:
            return False
        try:
            self._port.write(data)
            return True
        except serial.SerialTimeoutException:
            return False  # output buffer full: drop, the next frame supersedes it
        except (serial.SerialException, OSError, TypeError, ValueError):
            self._lost()
            return False

    def reopen(self) -> bool:
        """Open the path again after a loss (a USB adapter re-plugged at the same path); True if open.

        A successful reopen clears the closed-port fault; the caller re-sends any start-up commands.
        """
        if self._port is not None:
            return True
        try:
            self._port = serial.Serial(self.path, baudrate=self.baudrate, timeout=0, write_timeout=0)
        except (serial.SerialException, OSError, ValueError):
            return False
        self.closed_fault = False
        return True

    def _lost(self) -> None:
        self.closed_fault = True
        self.close()

    def close(self) -> None:
        if self._port is not None:
            with contextlib.suppress(serial.SerialException, OSError):  # closing a dead port
                self._port.close()
            self._port = None
