"""``ipd sim-devices`` as a subprocess: real ptys, the drivers' decoders on the other end."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

from ipd.core.frames import ActuatorCommand
from ipd.hardware.andros_link import encode_control, encode_init
from ipd.hardware.compass import CompassDecoder
from ipd.hardware.sensor_board import BoardDecoder

ROOT = Path(__file__).resolve().parents[1]


def read_for(fd: int, seconds: float) -> bytes:
    out = b""
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        r, _, _ = select.select([fd], [], [], left)
        if r:
            out += os.read(fd, 4096)
    return out


def test_sim_devices_serves_three_ptys_and_obeys_the_link():
    proc = subprocess.Popen(
        [sys.executable, "-m", "ipd", "sim-devices", "--clean", "--heading", "90"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        info = json.loads(proc.stdout.readline())
        assert set(info) >= {"compass", "sensor_board", "andros_link"}
        fds = {
            k: os.open(info[k], os.O_RDWR | os.O_NOCTTY) for k in ("compass", "sensor_board", "andros_link")
        }
        compass, board = CompassDecoder(), BoardDecoder()
        first = compass.feed(read_for(fds["compass"], 0.5))
        frames = board.feed(read_for(fds["sensor_board"], 0.3))
        assert first and abs(first[-1].heading_deg - 90.0) < 0.2
        assert frames and board.counts["crc"] == 0
        assert 200 <= frames[-1].ir_front <= 220  # level on the floor: the mounting height
        # Turn clockwise at 100 %: the compass must show the heading rising, lag and all.
        link = fds["andros_link"]
        os.write(link, encode_init())
        for seq in range(8):
            os.write(link, encode_control(seq, ActuatorCommand(0.0, 100.0)))
            time.sleep(0.2)
        later = compass.feed(read_for(fds["compass"], 0.3))
        assert later[-1].heading_deg > 110.0
        for fd in fds.values():
            os.close(fd)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert json.loads(err.strip().splitlines()[-1])["commands"] >= 8
