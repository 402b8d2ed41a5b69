"""Fuzz the JAUS codec and the service's datagram handler (``Controller.step``) (issue 8).

Every input is one datagram. It goes through ``jaus_codec.decode`` (which may only raise
``DecodeError``) and then, as an inbound datagram, through ``Controller.step`` on a healthy sensor
frame (which must never raise: bad input is counted, logged and dropped). A crash is any other
exception; the first one is printed with its input in hex and the exit status is 1.

Two engines:
* ``--engine atheris`` (coverage-guided libFuzzer, ``pip install atheris``): inputs from libFuzzer,
  seeded with a valid encoding of every message the codec knows;
* ``--engine mutate`` (no extra dependency): seeded random mutations of those encodings - bit
  flips, byte overwrites, truncations, splices, lying size fields - plus pure random bytes.

The controller is rebuilt every ``--fresh`` inputs, so fuzzed commands (Shutdown, Emergency,
Set Behavior, control requests: any of them can be granted) cannot park it in one state.

    .venv/bin/python tools/fuzz_datagrams.py --engine mutate --runs 1000000
    .venv/bin/python tools/fuzz_datagrams.py --engine atheris --runs 1000000
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time
from dataclasses import replace
from typing import Any


class Target:
    """The thing fuzzed: decode, then one ``Controller.step`` with the datagram in its inbox."""

    def __init__(self, fresh_every: int) -> None:
        import jaus_codec as jc
        from ipd.core.stair_geometry import StairParams
        from ipd.hardware.sim import SimulatedRobot
        from ipd.service.controller import Controller, Inbound

        self.jc, self.Controller, self.Inbound = jc, Controller, Inbound
        self.frame = SimulatedRobot(StairParams(7, 11, 4, 0.0), "ascend", seed=0).read(0.0)  # every age 0
        self.fresh_every = fresh_every
        self.inputs = self.decoded = self.malformed = 0
        self.states: set[str] = set()
        self._new()

    def _new(self) -> None:
        self.controller = self.Controller()
        self.k = 0

    def __call__(self, data: bytes) -> None:
        jc = self.jc
        self.inputs += 1
        try:
            jc.decode(data)
            self.decoded += 1
        except jc.DecodeError:
            self.malformed += 1
        t = self.k * 0.05
        framing = "opc" if self.inputs % 2 else "raw"
        self.controller.step(t, replace(self.frame, t=t), [self.Inbound(t, data, "127.0.0.1:9", framing)])
        self.k += 1
        if self.inputs % self.fresh_every == 0:
            self.states.add(self.controller.state)
            self._new()

    def summary(self) -> dict[str, Any]:
        return {
            "inputs": self.inputs,
            "decoded": self.decoded,
            "malformed": self.malformed,
            "states_seen": sorted(self.states),
        }


def seeds() -> list[bytes]:
    """A valid encoding of every message in the codec's registry, from an OCU to the IPD."""
    import jaus_codec as jc

    out = []
    for code, (cls, fixed) in sorted(jc.REGISTRY.items()):
        try:
            message = cls(**fixed)
            out.append(
                jc.encode(
                    message, destination=jc.Address(1, 1, 99, 1), source=jc.Address(2, 1, 40, 1), ack_nak=1
                )
            )
        except Exception:  # a message with required fields: its header alone still seeds the codes
            out.append(jc.Header(command_code=code, destination=jc.Address(1, 1, 99, 1)).pack())
    return out


def mutate(rng: random.Random, corpus: list[bytes]) -> bytes:
    data = bytearray(rng.choice(corpus))
    for _ in range(rng.randrange(1, 4)):
        op = rng.randrange(7)
        if op == 0 and data:
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
        elif op == 1 and data:
            data[rng.randrange(len(data))] = rng.randrange(256)
        elif op == 2:
            del data[rng.randrange(len(data) + 1) :]
        elif op == 3:
            data += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 16)))
        elif op == 4:
            other = rng.choice(corpus)
            cut = rng.randrange(len(other) + 1)
            data = data[: rng.randrange(len(data) + 1)] + other[cut:]
        elif op == 5 and len(data) >= 14:
            data[12:14] = rng.randrange(65536).to_bytes(2, "little")  # data-size field
        elif op == 6:
            data = bytearray(rng.randrange(256) for _ in range(rng.randrange(0, 64)))
    return bytes(data)


def run_mutate(runs: int, seed: int, fresh: int) -> dict[str, Any]:
    target = Target(fresh)
    corpus = seeds()
    rng = random.Random(seed)
    for _ in range(runs):
        data = mutate(rng, corpus)
        try:
            target(data)
        except Exception as exc:
            return {**target.summary(), "crash": f"{type(exc).__name__}: {exc}", "input_hex": data.hex()}
    return target.summary()


def run_atheris(runs: int, fresh: int) -> dict[str, Any]:
    import atheris

    with atheris.instrument_imports():
        import ipd.service.controller  # noqa: F401
        import jaus_codec  # noqa: F401
    target = Target(fresh)
    corpus_dir = _corpus_dir()
    t0 = time.monotonic()

    def one(data: bytes) -> None:
        target(data)
        if target.inputs >= runs:
            _report(target.summary(), "atheris", time.monotonic() - t0)
            os._exit(0)  # libFuzzer counts SystemExit as a crash; nothing crashed

    args = [sys.argv[0], f"-atheris_runs={runs + 1}", "-max_len=256", f"-artifact_prefix={corpus_dir}/"]
    atheris.Setup([*args, corpus_dir], one)
    atheris.Fuzz()
    return target.summary()


def _corpus_dir() -> str:
    import tempfile
    from pathlib import Path

    d = Path(tempfile.mkdtemp(prefix="ipd-fuzz-"))
    for i, s in enumerate(seeds()):
        (d / f"seed{i:03d}").write_bytes(s)
    return str(d)


def _report(summary: dict[str, Any], engine: str, wall: float) -> None:
    out = {"engine": engine, **summary, "crashes": int("crash" in summary), "seconds": round(wall, 1)}
    out["inputs_per_s"] = round(summary["inputs"] / wall) if wall else None
    print(json.dumps(out), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=("mutate", "atheris"), default="mutate")
    ap.add_argument("--runs", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fresh", type=int, default=500, help="rebuild the controller every N inputs")
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    if args.engine == "atheris":
        summary = run_atheris(args.runs, args.fresh)  # exits from inside libFuzzer when done
    else:
        summary = run_mutate(args.runs, args.seed, args.fresh)
    _report(summary, args.engine, time.monotonic() - t0)
    return 1 if "crash" in summary else 0


if __name__ == "__main__":
    raise SystemExit(main())
