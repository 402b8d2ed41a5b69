"""The drivers over real pseudo-terminals, faults included."""

from __future__ import annotations

import contextlib
import os
import tty

import pytest

from ipd.core.frames import ActuatorCommand
from ipd.hardware.andros_link import AndrosLink, LinkDecoder, decode_frame, encode_control
from ipd.hardware.compass import CompassDecoder, TCM2Compass, format_nmea, format_standard, parse_sentence
from ipd.hardware.facade import SerialConfig, SerialHardware
from ipd.hardware.sensor_board import BoardDecoder, SensorBoard, crc8, encode_frame


@pytest.fixture
def pty_pair():
    opened = []

    def make():
        master, slave = os.openpty()
        tty.setraw(slave)
        opened.append((master, slave))
        return master, os.ttyname(slave)

    yield make
    for m, s in opened:
        for fd in (m, s):
            with contextlib.suppress(OSError):
                os.close(fd)


def read_all(fd: int) -> bytes:
    import select

    out = b""
    while select.select([fd], [], [], 0.2)[0]:
        chunk = os.read(fd, 4096)
        if not chunk:
            break
        out += chunk
    return out


# --- parsers, no port ----------------------------------------------------------------------


def test_compass_sentences_and_checksum():
    r = parse_sentence(format_standard(123.4, -5.0, 2.5))
    assert (r.heading_deg, r.pitch_deg, r.roll_deg) == (123.4, -5.0, 2.5)
    assert parse_sentence(format_nmea(359.9)).heading_deg == 359.9
    # hand-worked: XOR of "C0.0P0.0R0.0"
    body = b"C0.0P0.0R0.0"
    x = 0
    for b in body:
        x ^= b
    assert format_standard(0, 0, 0) == b"$" + body + b"*" + f"{x:02X}".encode() + b"\r\n"


def test_compass_decoder_counts_faults():
    good = format_standard(10.0, 1.0, 2.0)
    bad = bytearray(good)
    bad[3] ^= 1
    d = CompassDecoder()
    out = d.feed(b"\x00\xffjunk" + good[:7])  # garbage then a partial line
    out += d.feed(good[7:] + bytes(bad) + good[:5] + good)  # a cut-off sentence before a good one
    assert [r.heading_deg for r in out] == [10.0, 10.0]
    assert d.counts["checksum"] >= 1 and d.counts["garbage"] >= 1


def test_board_frames_any_chunking_and_faults():
    assert crc8(b"123456789") == 0xF4
    frames = encode_frame(1, 10, 20, 30, 40) + encode_frame(2, 11, 21, 31, 41)
    corrupt = bytearray(encode_frame(3, 1, 2, 3, 4))
    corrupt[4] ^= 0x55
    stream = b"\xa5garbage" + frames + bytes(corrupt) + encode_frame(5, 9, 9, 9, 9)
    d = BoardDecoder()
    out = []
    for i in range(len(stream)):  # one byte at a time
        out += d.feed(stream[i : i + 1])
    assert [f.seq for f in out] == [1, 2, 5]
    assert d.counts["crc"] >= 1 and d.counts["lost"] == 2 and d.counts["garbage"] > 0


def test_link_placeholder_round_trip():
    cmd = ActuatorCommand(55.0, -12.0, 100.0, -100.0)
    seq, back = decode_frame(encode_control(7, cmd))
    assert seq == 7 and back == cmd
    dec = LinkDecoder()
    assert dec.feed(encode_control(1, cmd)) == []  # ignored before init
    assert dec.counts["bad"] == 1


# --- over ptys ------------------------------------------------------------------------------


def test_compass_over_pty_start_commands_partial_lines_and_silence(pty_pair):
    master, path = pty_pair()
    c = TCM2Compass(path)
    c.start()
    assert b"go\r\n" in read_all(master)
    assert c.poll() == [] and c.latest is None  # silence: nothing, no block, no raise
    s = format_standard(45.0, 3.0, -1.0)
    os.write(master, s[:6])
    assert c.poll() == []
    os.write(master, s[6:] + b"$C1.0P*00\r\n")
    got = _poll_until(c, lambda out: bool(out) and c.decoder.counts["checksum"] == 1)
    assert [r.heading_deg for r in got] == [45.0] and c.decoder.counts["checksum"] == 1
    c.close()


def test_board_over_pty_and_closed_port(pty_pair):
    master, path = pty_pair()
    b = SensorBoard(path)
    os.write(master, encode_frame(9, 100, 101, 50, 60) + b"\x13\x37")
    read = []
    for _ in range(20):
        read += b.poll()
        if read:
            break
    assert read[0].ir_front == 100
    os.close(master)
    for _ in range(5):
        b.poll()
    assert b.faults == ("sensor_board:closed",)


def test_andros_link_rate_limited_to_5hz(pty_pair):
    master, path = pty_pair()
    link = AndrosLink(path)
    for i in range(40):  # 2 s of 20 Hz ticks
        link.write(ActuatorCommand(float(i), 0, 0, 0), i * 0.05)
    dec = LinkDecoder()
    frames = dec.feed(read_all(master))
    assert dec.initialised and len(frames) == 10
    assert frames[-1][1].linear_x_pct == 36.0  # the newest command at each slot


def test_facade_frame_ages_and_faults(pty_pair):
    m_board, p_board = pty_pair()
    m_comp, p_comp = pty_pair()
    m_link, p_link = pty_pair()
    hw = SerialHardware(SerialConfig(p_comp, p_board, p_link))
    f0 = hw.read(0.0)
    assert f0.ir_front_adc is None and f0.ir_age_s == float("inf")
    os.write(m_board, encode_frame(0, 120, 121, 128, 128))
    os.write(m_comp, format_standard(90.0, 10.0, 0.0))
    frame, t_ir = None, None
    for i in range(50):
        frame = hw.read(0.05 * (i + 1))
        if frame.ir_front_adc is not None and t_ir is None:
            t_ir = frame.t  # the two ptys deliver independently: the board may come a tick first
        if frame.ir_front_adc is not None and frame.heading_deg is not None:
            break
    assert frame.ir_front_adc == 120 and frame.heading_deg == 90.0 and frame.track_front_deg is not None
    assert frame.ir_age_s == pytest.approx(frame.t - t_ir)
    t_new = frame.t
    later = hw.read(t_new + 0.5)  # silence: values kept, flagged stale
    assert later.ir_front_adc == 120 and later.ir_age_s == pytest.approx(t_new + 0.5 - t_ir)
    os.write(m_comp, b"$C1.0*00\r\n")
    assert any(f == "compass:checksum" for f in _faults_soon(hw, t_new + 0.6))
    hw.write(ActuatorCommand(10, 0, 0, 0), t_new)
    assert b"ANDROS" in read_all(m_link)
    hw.close()


def _poll_until(device, done, attempts: int = 50) -> list:
    """Poll a non-blocking driver until ``done(out)``: a pty delivers a write a moment later."""
    import select

    out: list = []
    for _ in range(attempts):
        out += device.poll()
        if done(out):
            break
        select.select([], [], [], 0.01)
    return out


def _faults_soon(hw, t):
    out = []
    for i in range(20):
        out += hw.read(t + i * 0.05).faults
        if out:
            break
    return out
