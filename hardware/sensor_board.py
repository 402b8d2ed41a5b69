"""The sensor board: four analogue channels (2 GP2D12, 2 DWT) through the TLC545 8-bit ADC.

The thesis's board was a RabbitCore microcontroller (2.3.1, 2.3.2) whose wire format it does not
give; this is a small framed protocol a microcontroller can implement in a few lines (specified in
``docs/sensor_board_protocol.md``). One frame per 20 Hz poll, 8 bytes:

    0xA5 0x5A | seq | ir_front | ir_rear | dwt_front | dwt_rear | crc8

``seq`` counts frames mod 256 (gaps reveal lost frames), the four channels are raw TLC545 counts
(0..255), ``crc8`` is CRC-8/SMBUS (polynomial 0x07, init 0x00, no reflection, no final XOR) over the
five bytes ``seq..dwt_rear``. The decoder resynchronises on the sync pair after any bad byte.
"""

from __future__ import annotations

from dataclasses import dataclass

from ipd.hardware.serial_port import NonBlockingPort

BAUDRATE = 57600  # the Rabbit's diagnostic link rate (thesis 4.1.1); 160 B/s needed at 20 Hz
SYNC = b"\xa5\x5a"
FRAME_LEN = 8


def _crc8_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        c = byte
        for _ in range(8):
            c = ((c << 1) ^ 0x07) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return tuple(table)


_CRC8 = _crc8_table()


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS: poly 0x07, init 0, check value crc8(b"123456789") == 0xF4."""
    c = 0
    for b in data:
        c = _CRC8[c ^ b]
    return c


@dataclass(frozen=True, slots=True)
class BoardFrame:
    seq: int
    ir_front: int
    ir_rear: int
    dwt_front: int
    dwt_rear: int


def encode_frame(seq: int, ir_front: int, ir_rear: int, dwt_front: int, dwt_rear: int) -> bytes:
    """One frame; channel counts are clamped to 0..255, ``seq`` taken mod 256."""
    payload = bytes(
        [seq & 0xFF, *(max(0, min(255, int(v))) for v in (ir_front, ir_rear, dwt_front, dwt_rear))]
    )
    return SYNC + payload + bytes([crc8(payload)])


class BoardDecoder:
    """Streaming decoder: bytes in (any chunking), frames out; bad CRCs, junk and seq gaps counted."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._last_seq: int | None = None
        self.counts: dict[str, int] = {"ok": 0, "crc": 0, "garbage": 0, "lost": 0}

    def feed(self, data: bytes) -> list[BoardFrame]:
        self._buf += data
        out: list[BoardFrame] = []
        while True:
            i = self._buf.find(SYNC)
            if i < 0:
                # Keep a trailing 0xA5: it may be the first half of the next sync.
                keep = 1 if self._buf.endswith(SYNC[:1]) else 0
                self.counts["garbage"] += len(self._buf) - keep
                del self._buf[: len(self._buf) - keep]
                return out
            if i:
                self.counts["garbage"] += i
                del self._buf[:i]
            if len(self._buf) < FRAME_LEN:
                return out
            payload = bytes(self._buf[2:7])
            if crc8(payload) != self._buf[7]:
                self.counts["crc"] += 1
                del self._buf[:1]  # resync: a sync pair may start inside this false frame
                continue
            del self._buf[:FRAME_LEN]
            seq = payload[0]
            if self._last_seq is not None:
                self.counts["lost"] += (seq - self._last_seq - 1) % 256
            self._last_seq = seq
            self.counts["ok"] += 1
            out.append(BoardFrame(*payload))


class SensorBoard:
    """The board on a serial port; ``poll()`` never blocks and returns the frames that arrived."""

    def __init__(self, path: str, baudrate: int = BAUDRATE) -> None:
        self.port = NonBlockingPort(path, baudrate)
        self.decoder = BoardDecoder()
        self.latest: BoardFrame | None = None

    def poll(self) -> list[BoardFrame]:
        frames = self.decoder.feed(self.port.read_available())
        if frames:
            self.latest = frames[-1]
        return frames

    @property
    def faults(self) -> tuple[str, ...]:
        return ("sensor_board:closed",) if self.port.closed_fault else ()

    def close(self) -> None:
        self.port.close()
