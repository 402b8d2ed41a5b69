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


DEADLINE_S = 20.0
"""Generous: the device simulator answers within a tick or two; a loaded machine may be slow."""


def read_until(fd: int, decoder, done, deadline_s: float = DEADLINE_S) -> list:
    """Feed ``decoder`` from ``fd`` until ``done(items)`` is true of what it decoded, or the deadline
    passes (the caller's assert then fails)."""
    items: list = []
    end = time.monotonic() + deadline_s
    while not done(items) and (left := end - time.monotonic()) > 0:
        r, _, _ = select.select([fd], [], [], left)
        if r:
            items += decoder.feed(os.read(fd, 4096))
    return items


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
        first = read_until(fds["compass"], compass, bool)
        frames = read_until(fds["sensor_board"], board, bool)
        assert first and abs(first[-1].heading_deg - 90.0) < 0.2
        assert frames and board.counts["crc"] == 0
        assert 200 <= frames[-1].ir_front <= 220  # level on the floor: the mounting height
        # Turn clockwise at 100 %: the compass must show the heading rising, lag and all. The link is
        # fed at its 5 Hz (one command each 0.2 s of compass data) until the heading is past 110 deg.
        link = fds["andros_link"]
        os.write(link, encode_init())
        sent, later, end = 0, [], time.monotonic() + DEADLINE_S
        turned = lambda items: bool(items) and items[-1].heading_deg > 110.0  # noqa: E731
        while not turned(later) and time.monotonic() < end:
            os.write(link, encode_control(sent, ActuatorCommand(0.0, 100.0)))
            sent += 1
            later += read_until(fds["compass"], compass, turned, deadline_s=0.2)  # the link's 5 Hz
        assert turned(later)
        for fd in fds.values():
            os.close(fd)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert json.loads(err.strip().splitlines()[-1])["commands"] >= sent
