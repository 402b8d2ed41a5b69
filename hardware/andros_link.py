"""The Andros link: the initialisation string, then control frames at no more than 5 Hz (thesis 2.1).

The embedded controller enters "ready" only after an initialisation string and accepts control data
at most five times a second; the real stream format is proprietary (under NDA), so the frame
encoder is replaceable: anything with ``init_bytes()`` and ``encode(seq, command)`` will do.

The shipped :class:`PlaceholderEncoder` is NOT the Andros format. It is a documented stand-in,
ASCII so a log or a terminal shows it, checksummed like NMEA (XOR of the bytes between ``$`` and ``*``):

    init:    $ANDROS,INIT*hh\\r\\n
    control: $ANDROS,<seq>,<linear_x>,<rotational_z>,<front_track>,<rear_track>*hh\\r\\n

with ``seq`` 0..65535 wrapping and the four efforts as signed integer percent, -100..100, in the
:class:`ipd.core.frames.ActuatorCommand` conventions. :class:`LinkDecoder` reads that stream back, so the
simulator can play the robot's end of the link.
"""

from __future__ import annotations

from typing import Protocol

from ipd.core.frames import STOP, ActuatorCommand
from ipd.hardware.sentence import checksum, wrap
from ipd.hardware.serial_port import NonBlockingPort

BAUDRATE = 9600  # placeholder; the real rate belongs to the robot's controller
MAX_RATE_HZ = 5.0  # thesis 2.1


class FrameEncoder(Protocol):
    def init_bytes(self) -> bytes: ...

    def encode(self, seq: int, command: ActuatorCommand) -> bytes: ...


class PlaceholderEncoder:
    """The documented stand-in for the NDA stream (module docstring)."""

    def init_bytes(self) -> bytes:
        return wrap("ANDROS,INIT")

    def encode(self, seq: int, command: ActuatorCommand) -> bytes:
        c = command.clamped()
        pcts = (c.linear_x_pct, c.rotational_z_pct, c.front_track_pct, c.rear_track_pct)
        return wrap("ANDROS," + ",".join([str(seq & 0xFFFF), *(str(round(v)) for v in pcts)]))


def encode_init() -> bytes:
    return PlaceholderEncoder().init_bytes()


def encode_control(seq: int, command: ActuatorCommand) -> bytes:
    return PlaceholderEncoder().encode(seq, command)


class LinkFrameError(ValueError):
    pass


def decode_frame(line: bytes) -> tuple[int, ActuatorCommand] | None:
    """One placeholder line -> ``(seq, command)``, or ``None`` for the init string.

    Raises :class:`LinkFrameError` for anything else.
    """
    line = line.strip()
    if not line.startswith(b"$") or b"*" not in line:
        raise LinkFrameError(f"not a frame: {line[:20]!r}")
    body, _, tail = line[1:].rpartition(b"*")
    try:
        ok = len(tail) == 2 and int(tail, 16) == checksum(body)
    except ValueError:
        ok = False
    if not ok:
        raise LinkFrameError(f"bad checksum: {line[:20]!r}")
    fields = body.decode("ascii", errors="replace").split(",")
    if fields == ["ANDROS", "INIT"]:
        return None
    if len(fields) != 6 or fields[0] != "ANDROS":
        raise LinkFrameError(f"bad fields: {fields!r}")
    try:
        seq, *pcts = (int(f) for f in fields[1:])
    except ValueError:
        raise LinkFrameError(f"bad number: {fields!r}") from None
    if any(abs(p) > 100 for p in pcts):
        raise LinkFrameError(f"effort out of range: {pcts!r}")
    return seq, ActuatorCommand(*(float(p) for p in pcts))


class LinkDecoder:
    """Streaming decoder of the placeholder stream (the robot's end); bad lines counted, dropped."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.initialised = False
        self.counts: dict[str, int] = {"ok": 0, "init": 0, "bad": 0}

    def feed(self, data: bytes) -> list[tuple[int, ActuatorCommand]]:
        self._buf += data
        out: list[tuple[int, ActuatorCommand]] = []
        while (end := self._buf.find(b"\n")) >= 0:
            line = bytes(self._buf[: end + 1])
            del self._buf[: end + 1]
            try:
                frame = decode_frame(line)
            except LinkFrameError:
                self.counts["bad"] += 1
                continue
            if frame is None:
                self.initialised = True
                self.counts["init"] += 1
            elif self.initialised:  # the controller ignores control data until initialised
                self.counts["ok"] += 1
                out.append(frame)
            else:
                self.counts["bad"] += 1
        if len(self._buf) > 256:
            self.counts["bad"] += 1
            self._buf.clear()
        return out


class RateLimiter:
    """At most one send per ``1 / rate_hz`` on the caller's clock."""

    def __init__(self, rate_hz: float) -> None:
        self.period = 1.0 / rate_hz
        self._last: float | None = None

    def due(self, t: float) -> bool:
        if self._last is None or t - self._last >= self.period - 1e-9:
            self._last = t
            return True
        return False


class AndrosLink:
    """Sends the init string once, then the latest command at most ``rate_hz`` times a second.

    ``write`` may be called every tick (20 Hz): it keeps the newest command and sends it when a slot
    is due, so the stream carries the latest intent and never exceeds the controller's rate.
    """

    def __init__(
        self,
        path: str,
        encoder: FrameEncoder | None = None,
        rate_hz: float = MAX_RATE_HZ,
        baudrate: int = BAUDRATE,
    ) -> None:
        self.port = NonBlockingPort(path, baudrate)
        self.encoder: FrameEncoder = encoder or PlaceholderEncoder()
        self.limiter = RateLimiter(min(rate_hz, MAX_RATE_HZ))
        self.pending: ActuatorCommand = STOP
        self.seq = 0
        self.sent = 0
        self._initialised = False

    def start(self) -> None:
        if not self._initialised:
            self._initialised = self.port.write(self.encoder.init_bytes())

    def restart(self) -> None:
        """After the port was reopened: the controller needs the initialisation string again."""
        self._initialised = False
        self.start()

    def write(self, command: ActuatorCommand, t: float) -> bool:
        """Hand over this tick's command; True if a frame went out now."""
        self.pending = command
        if not self._initialised:
            self.start()
        if not self.limiter.due(t):
            return False
        ok = self.port.write(self.encoder.encode(self.seq, command))
        self.seq = (self.seq + 1) & 0xFFFF
        self.sent += ok
        return ok

    @property
    def faults(self) -> tuple[str, ...]:
        return ("andros:closed",) if self.port.closed_fault else ()

    def close(self) -> None:
        if self.port.is_open and self._initialised:
            self.port.write(self.encoder.encode(self.seq, STOP))
        self.port.close()
