"""Flood a JAUS UDP port on 127.0.0.1 with valid, malformed and unauthorized datagrams (issue 8).

Bounded in count and time, loopback only: a load generator for ``tools/bench.py`` and by hand.
A third of the datagrams are valid Query Component Status, a third malformed (random bytes, cut
headers, lying data-size fields), a third commands from an OCU that holds no control (Standby,
Shutdown, Set Behavior 2; no control request, so it never holds control). Prints one JSON object.

    .venv/bin/python tools/flood.py --to 127.0.0.1:3794 --rate 5000 --seconds 10
"""

from __future__ import annotations

import argparse
import json
import random
import socket
import sys
import time

import jaus_codec as jc
from jaus_codec.framing import OPC_PREFIX

INTRUDER = jc.Address(9, 1, 40, 1)
IPD = jc.Address(1, 1, 99, 1)
MAX_COUNT = 10_000_000
MAX_SECONDS = 3600.0


def _valid(rng: random.Random, seq: int) -> bytes:
    return jc.encode(jc.QueryComponentStatus(), destination=IPD, source=INTRUDER, sequence_number=seq)


def _malformed(rng: random.Random, seq: int) -> bytes:
    good = _valid(rng, seq)
    pick = rng.randrange(3)
    if pick == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 48)))
    if pick == 1:
        return good[: rng.randrange(1, 16)]  # a cut header
    bad = bytearray(good)
    bad[12] = rng.randrange(1, 256)  # the data-size field lies
    return bytes(bad)


def _unauthorized(rng: random.Random, seq: int) -> bytes:
    message = rng.choice(
        [
            jc.Standby(),
            jc.Shutdown(),
            jc.SetBehavior(
                behavior=2,
                presence_vector=0b10111,
                parameter_1=7,
                parameter_2=11,
                parameter_3=3,
                parameter_5=0.0,
            ),
        ]
    )
    return jc.encode(message, destination=IPD, source=INTRUDER, sequence_number=seq, ack_nak=1)


KINDS = (("valid", _valid), ("malformed", _malformed), ("unauthorized", _unauthorized))


def flood(
    host: str, port: int, rate: float, seconds: float, count: int | None = None, seed: int = 0
) -> dict[str, object]:
    """Send at ``rate`` datagrams/s for ``seconds`` (or ``count`` datagrams), in 5 ms bursts."""
    if host not in ("127.0.0.1", "localhost"):
        raise ValueError("the flooder sends to 127.0.0.1 only")
    seconds = min(seconds, MAX_SECONDS)
    limit = min(count if count is not None else MAX_COUNT, MAX_COUNT)
    rng = random.Random(seed)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    sent = dict.fromkeys((k for k, _ in KINDS), 0)
    errors = replies = 0
    burst_s = 0.005
    t0 = time.monotonic()
    n = 0
    while n < limit and (now := time.monotonic()) - t0 < seconds:
        due = min(limit, int((now - t0 + burst_s) * rate))
        while n < due:
            kind, make = KINDS[n % 3]
            data = make(rng, n & 0xFFFF)
            try:
                sock.sendto(OPC_PREFIX + data if n % 2 else data, (host, port))
                sent[kind] += 1
            except (BlockingIOError, OSError):
                errors += 1
            n += 1
        while True:  # drain the service's replies so they cost us nothing
            try:
                sock.recv(65536)
                replies += 1
            except (BlockingIOError, OSError):
                break
        time.sleep(max(0.0, t0 + (n / rate) - time.monotonic()))
    wall = time.monotonic() - t0
    sock.close()
    total = sum(sent.values())
    return {
        "sent": total,
        "by_kind": sent,
        "send_errors": errors,
        "replies": replies,
        "seconds": round(wall, 3),
        "rate_per_s": round(total / wall, 1) if wall else None,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--to", default="127.0.0.1:3794", metavar="HOST:PORT")
    ap.add_argument("--rate", type=float, default=5000.0, help="datagrams a second")
    ap.add_argument("--seconds", type=float, default=10.0, help=f"at most this long (cap {MAX_SECONDS:g})")
    ap.add_argument("--count", type=int, default=None, help=f"at most this many (cap {MAX_COUNT})")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    host, _, port = args.to.rpartition(":")
    try:
        out = flood(host, int(port), args.rate, args.seconds, args.count, args.seed)
    except ValueError as exc:
        print(f"flood: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
