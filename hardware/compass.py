"""PNI TCM2-20 tilt-compensated compass (thesis 2.3.3): sentence formatter, parser and driver.

The TCM2 talks RS-232 at 38400 baud (SPEC.md 2: the thesis's "38.6 kBaud" is 38400) and, once told
to, streams one sentence per sample at 20 Hz in one of two forms:

* PNI standard: ``$C<heading>P<pitch>R<roll>[T<temp>][X..Y..Z..][E<err>]*hh\\r\\n``
* NMEA 0183:    ``$HCHDM,<heading>,M*hh\\r\\n`` (heading only)

``hh`` is the XOR of every byte between ``$`` and ``*``, two hex digits. Bad sentences (partial
lines, bad checksums, garbage bytes) are counted and dropped, never raised into the tick.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ipd.hardware.sentence import checksum, wrap
from ipd.hardware.serial_port import NonBlockingPort

BAUDRATE = 38400
# Commands that put a TCM2 into continuous PNI standard output (TCM2 manual, "Commands"):
# halt any output, select the standard sentence with compass/pitch/roll fields, then "go".
START_COMMANDS: tuple[bytes, ...] = (b"h\r\n", b"sdo=t\r\n", b"ec=e\r\n", b"ep=e\r\n", b"er=e\r\n", b"go\r\n")
STOP_COMMAND = b"h\r\n"
MAX_SENTENCE = 96  # longest sentence with every optional field is well under this


def format_standard(
    heading_deg: float, pitch_deg: float, roll_deg: float, temp_c: float | None = None
) -> bytes:
    """One PNI standard sentence, 0.1 deg resolution (thesis 2.3.3), e.g. ``$C328.3P-2.1R1.5*hh``."""
    body = f"C{heading_deg % 360.0:.1f}P{pitch_deg:.1f}R{roll_deg:.1f}"
    if temp_c is not None:
        body += f"T{temp_c:.1f}"
    return wrap(body)


def format_nmea(heading_deg: float) -> bytes:
    """One NMEA ``HCHDM`` (magnetic heading) sentence."""
    return wrap(f"HCHDM,{heading_deg % 360.0:.1f},M")


@dataclass(frozen=True, slots=True)
class CompassReading:
    heading_deg: float
    pitch_deg: float | None = None
    roll_deg: float | None = None
    error_code: str | None = None  # the E field: the TCM2 flags magnetic distortion / out of range


_NUM = r"[-+]?\d+(?:\.\d+)?"
_STANDARD = re.compile(rf"C(?P<c>{_NUM})(?:P(?P<p>{_NUM}))?(?:R(?P<r>{_NUM}))?(?P<rest>.*)")
_ERROR = re.compile(r"E(?P<e>[0-9A-Fa-f]{3})")


class SentenceError(ValueError):
    """Why a sentence was dropped (the counters key on ``kind``)."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind


def parse_sentence(line: bytes) -> CompassReading:
    """Parse one sentence (with or without the line ending); raises :class:`SentenceError`."""
    line = line.strip()
    if not line.startswith(b"$") or b"*" not in line:
        raise SentenceError("garbage", repr(line[:20]))
    body, _, tail = line[1:].rpartition(b"*")
    try:
        want = int(tail[:2], 16)
    except ValueError:
        raise SentenceError("garbage", f"checksum field {tail!r}") from None
    if len(tail) != 2 or checksum(body) != want:
        raise SentenceError("checksum", repr(line[:20]))
    text = body.decode("ascii", errors="replace")
    if text.startswith("HCHDM,"):
        fields = text.split(",")
        try:
            return CompassReading(float(fields[1]) % 360.0)
        except (IndexError, ValueError):
            raise SentenceError("format", text) from None
    m = _STANDARD.fullmatch(text)
    if m is None:
        raise SentenceError("format", text)
    err = _ERROR.search(m["rest"])
    heading = float(m["c"])
    if not 0.0 <= heading <= 360.0:
        raise SentenceError("format", f"heading {heading}")
    return CompassReading(
        heading % 360.0,
        float(m["p"]) if m["p"] is not None else None,
        float(m["r"]) if m["r"] is not None else None,
        err["e"] if err else None,
    )


class SentenceSplitter:
    """Streaming: bytes in, complete ``$...`` lines out; junk between sentences is counted as garbage."""

    def __init__(self, max_len: int = MAX_SENTENCE) -> None:
        self.max_len = max_len
        self._buf = bytearray()
        self.garbage_bytes = 0

    def feed(self, data: bytes) -> list[bytes]:
        self._buf += data
        lines: list[bytes] = []
        while True:
            start = self._buf.find(b"$")
            if start < 0:
                self.garbage_bytes += len(self._buf.strip(b"\r\n"))
                self._buf.clear()
                return lines
            if start:
                self.garbage_bytes += len(bytes(self._buf[:start]).strip(b"\r\n"))
                del self._buf[:start]
            end = self._buf.find(b"\n")
            nxt = self._buf.find(b"$", 1)
            if 0 <= nxt < (end if end >= 0 else len(self._buf)):
                # A new sentence began before this one ended: the first was cut short.
                lines.append(bytes(self._buf[:nxt]))
                del self._buf[:nxt]
                continue
            if end < 0:
                if len(self._buf) > self.max_len:
                    self.garbage_bytes += len(self._buf)
                    self._buf.clear()
                return lines
            lines.append(bytes(self._buf[: end + 1]))
            del self._buf[: end + 1]


class CompassDecoder:
    """Bytes in, readings out, with counters of what was dropped (never raises)."""

    def __init__(self) -> None:
        self.splitter = SentenceSplitter()
        self.counts: dict[str, int] = {"ok": 0, "checksum": 0, "format": 0, "garbage": 0}

    def feed(self, data: bytes) -> list[CompassReading]:
        out: list[CompassReading] = []
        for line in self.splitter.feed(data):
            try:
                out.append(parse_sentence(line))
                self.counts["ok"] += 1
            except SentenceError as exc:
                self.counts[exc.kind] += 1
        self.counts["garbage"] += self.splitter.garbage_bytes
        self.splitter.garbage_bytes = 0
        return out


class TCM2Compass:
    """The TCM2-20 on a serial port: ``start()`` sends the start commands, ``poll()`` never blocks."""

    def __init__(self, path: str, baudrate: int = BAUDRATE) -> None:
        self.port = NonBlockingPort(path, baudrate)
        self.decoder = CompassDecoder()
        self.latest: CompassReading | None = None

    def start(self) -> None:
        for cmd in START_COMMANDS:
            self.port.write(cmd)

    def poll(self) -> list[CompassReading]:
        """Readings completed since the last poll (oldest first); the newest is kept as ``latest``."""
        readings = self.decoder.feed(self.port.read_available())
        if readings:
            self.latest = readings[-1]
        return readings

    @property
    def faults(self) -> tuple[str, ...]:
        return ("compass:closed",) if self.port.closed_fault else ()

    def close(self) -> None:
        if self.port.is_open:
            self.port.write(STOP_COMMAND)
        self.port.close()
