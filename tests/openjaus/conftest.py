"""The OpenJAUS 3.3.0c reference peer, built once per test run into ``.cache/openjaus``.

The source is the unmodified upstream tree next to the repository (``../shared/peers``, found by
walking up from the repo, or ``$OPENJAUS_PEERS``); ``build-openjaus.sh`` rebuilds only what changed,
so a warm cache costs a relink. Our own OpenJAUS-side test program (``ocu.c``, an ojCmpt OCU) is
compiled against its libraries here too. No compiler or no source: a failure when ``$CI`` is set
(CI must run these tests), a skip otherwise.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CACHE = REPO / ".cache" / "openjaus"
HERE = Path(__file__).resolve().parent
# Compile flags of build-openjaus.sh: jaus.h knows only i386/arm/ppc byte orders, so say it.
CFLAGS = ["-O1", "-w", "-D__LITTLE_ENDIAN__", "-std=gnu99"]


@dataclass(frozen=True)
class OpenJaus:
    source: Path  # openjaus-3.3.0c
    build: Path
    libjaus_so: Path
    node_manager: Path
    ocu: Path


def _unavailable(why: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"OpenJAUS peer unavailable in CI: {why}")
    pytest.skip(f"OpenJAUS peer unavailable: {why}")


def find_peers() -> Path | None:
    env = os.environ.get("OPENJAUS_PEERS")
    if env:
        return Path(env)
    for parent in REPO.parents:
        candidate = parent / "shared" / "peers"
        if (candidate / "build-openjaus.sh").is_file():
            return candidate
    return None


@pytest.fixture(scope="session")
def openjaus() -> OpenJaus:
    peers = find_peers()
    if peers is None or not (peers / "build-openjaus.sh").is_file():
        _unavailable("no ../shared/peers/build-openjaus.sh (set OPENJAUS_PEERS)")
    missing = [tool for tool in ("gcc", "g++", "ar") if shutil.which(tool) is None]
    if missing:
        _unavailable(f"no {', '.join(missing)} (apt-get install gcc g++ make)")
    CACHE.mkdir(parents=True, exist_ok=True)
    build = subprocess.run(
        ["bash", str(peers / "build-openjaus.sh"), str(CACHE)], capture_output=True, text=True, timeout=1800
    )
    if build.returncode != 0:
        pytest.fail(f"build-openjaus.sh failed:\n{build.stderr[-3000:]}")
    source = peers / "openjaus-3.3.0c"
    ocu = CACHE / "bin" / "ipd_test_ocu"
    ocu_src = HERE / "ocu.c"
    if not ocu.exists() or ocu.stat().st_mtime < max(
        ocu_src.stat().st_mtime, (CACHE / "libopenJaus.a").stat().st_mtime
    ):
        obj = CACHE / "obj" / "ipd_test_ocu.o"
        includes = [f"-I{source / 'libjaus' / 'include'}", f"-I{source / 'libopenJaus' / 'include'}"]
        for cmd in (
            ["gcc", *CFLAGS, *includes, "-c", str(ocu_src), "-o", str(obj)],
            [
                "g++",
                str(obj),
                str(CACHE / "libopenJaus.a"),
                str(CACHE / "libjaus.a"),
                "-lpthread",
                "-lm",
                "-o",
                str(ocu),
            ],
        ):
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            if done.returncode != 0:
                pytest.fail(f"building the test OCU failed: {' '.join(cmd)}\n{done.stderr[-3000:]}")
    return OpenJaus(source, CACHE, CACHE / "libjaus.so", CACHE / "bin" / "ojNodeManager", ocu)


# Command code -> libjaus message name (``<name>MessageFromJausMessage`` / ``ToJausMessage``), for
# every message ipd sends or these tests encode. Codes not here (the IPD's experimental 0x1FF1..,
# 0x3FF1.., 0x5FF1..) have no libjaus struct and go through the generic JausMessage only.
LIBJAUS_NAMES = {
    0x0001: "setComponentAuthority",
    0x0006: "setEmergency",
    0x0008: "createServiceConnection",
    0x0009: "confirmServiceConnection",
    0x000D: "requestComponentControl",
    0x000E: "releaseComponentControl",
    0x000F: "confirmComponentControl",
    0x0010: "rejectComponentControl",
    0x01F0: "createEvent",
    0x01F2: "cancelEvent",
    0x01F3: "confirmEventRequest",
    0x0405: "setWrenchEffort",
    0x2001: "queryComponentAuthority",
    0x2002: "queryComponentStatus",
    0x2202: "queryHeartbeatPulse",
    0x2402: "queryGlobalPose",
    0x2405: "queryWrenchEffort",
    0x2B00: "queryIdentification",
    0x2B01: "queryConfiguration",
    0x2B03: "queryServices",
    0x4001: "reportComponentAuthority",
    0x4002: "reportComponentStatus",
    0x400D: "reportComponentControl",
    0x41F1: "event",
    0x4202: "reportHeartbeatPulse",
    0x4402: "reportGlobalPose",
    0x4405: "reportWrenchEffort",
    0x4B00: "reportIdentification",
    0x4B01: "reportConfiguration",
    0x4B03: "reportServices",
}


class LibJaus:
    """OpenJAUS libjaus through ctypes: a message's bytes -> its C struct -> bytes again."""

    def __init__(self, path: Path) -> None:
        import ctypes

        self.ctypes = ctypes
        lib = self.lib = ctypes.CDLL(str(path))
        vp, buf, uint = ctypes.c_void_p, ctypes.c_char_p, ctypes.c_uint
        lib.jausMessageCreate.restype = vp
        lib.jausMessageFromBuffer.argtypes = (vp, buf, uint)
        lib.jausMessageToBuffer.argtypes = (vp, buf, uint)
        lib.jausMessageSize.argtypes = (vp,)
        lib.jausMessageSize.restype = uint
        lib.jausMessageDestroy.argtypes = (vp,)
        for name in LIBJAUS_NAMES.values():
            getattr(lib, f"{name}MessageFromJausMessage").restype = vp
            getattr(lib, f"{name}MessageFromJausMessage").argtypes = (vp,)
            getattr(lib, f"{name}MessageToJausMessage").restype = vp
            getattr(lib, f"{name}MessageToJausMessage").argtypes = (vp,)
            getattr(lib, f"{name}MessageDestroy").argtypes = (vp,)

    def round_trip(self, wire: bytes) -> bytes | None:
        """libjaus's decode then encode of one whole message (None: libjaus refuses to decode it)."""
        lib = self.lib
        message = lib.jausMessageCreate()
        try:
            if not lib.jausMessageFromBuffer(message, wire, len(wire)):
                return None
            name = LIBJAUS_NAMES.get(int.from_bytes(wire[2:4], "little"))
            out = message
            if name is not None:
                typed = getattr(lib, f"{name}MessageFromJausMessage")(message)
                if not typed:
                    return None
                out = getattr(lib, f"{name}MessageToJausMessage")(typed)
                getattr(lib, f"{name}MessageDestroy")(typed)
            size = lib.jausMessageSize(out)
            buffer = self.ctypes.create_string_buffer(size)
            ok = lib.jausMessageToBuffer(out, buffer, size)
            if out != message:
                lib.jausMessageDestroy(out)
            return buffer.raw if ok else None
        finally:
            lib.jausMessageDestroy(message)

    def typed(self, code: int) -> bool:
        return code in LIBJAUS_NAMES


@pytest.fixture(scope="session")
def libjaus(openjaus: OpenJaus) -> LibJaus:
    return LibJaus(openjaus.libjaus_so)
