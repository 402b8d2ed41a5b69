"""Encodes and decodes per second on one core, as one JSON object (issue 2's speed aim: >= 200,000/s).

Run: ``.venv/bin/python tools/bench_codec.py [--seconds S]``. Messages: Set Wrench Effort with all 12
fields, Report Global Pose with all 9 fields, Set Behavior 1 with all 8 parameters.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

from jaus_codec import (
    Address,
    ReportGlobalPose,
    SetBehavior,
    SetWrenchEffort,
    TimeStamp,
    decode,
    encode,
)

CASES = {
    "SetWrenchEffort": SetWrenchEffort(
        propulsive_linear_x=50.0,
        propulsive_linear_y=-10.0,
        propulsive_linear_z=0.0,
        propulsive_rotational_x=1.0,
        propulsive_rotational_y=-2.0,
        propulsive_rotational_z=25.0,
        resistive_linear_x=10.0,
        resistive_linear_y=20.0,
        resistive_linear_z=30.0,
        resistive_rotational_x=40.0,
        resistive_rotational_y=50.0,
        resistive_rotational_z=60.0,
    ),
    "ReportGlobalPose": ReportGlobalPose(
        latitude_deg=29.6465,
        longitude_deg=-82.3533,
        elevation_m=54.0,
        position_rms_m=1.5,
        roll_rad=0.01,
        pitch_rad=0.45,
        yaw_rad=-1.2,
        attitude_rms_rad=0.02,
        time_stamp=TimeStamp(millisec=250, second=30, minute=15, hour=12, day=3),
    ),
    "SetBehavior1": SetBehavior(
        behavior=1,
        parameter_1=7,
        parameter_2=11,
        parameter_3=12,
        parameter_4=0,
        parameter_5=90.0,
        parameter_6=0.0,
        parameter_7=0.0,
        parameter_8=0.0,
    ),
}


def _rate(fn, arg, seconds: float) -> float:
    """Calls per second of ``fn(arg)``: the best of many batches of 5000 calls over ``seconds``.

    The best batch, not the mean, because the machine is shared: other load only slows batches down.
    """
    batch = 5000
    best = 0.0
    deadline = time.perf_counter() + seconds
    while True:
        start = time.perf_counter()
        for _ in range(batch):
            fn(arg)
        end = time.perf_counter()
        best = max(best, batch / (end - start))
        if end >= deadline:
            return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement")
    args = parser.parse_args(argv)
    destination, source = Address(1, 1, 33, 1), Address(1, 1, 99, 1)
    result: dict[str, object] = {"python": platform.python_version(), "seconds_per_case": args.seconds}
    for name, message in CASES.items():
        wire = encode(message, destination=destination, source=source)

        def enc(m, d=destination, s=source):
            return encode(m, destination=d, source=s)

        result[name] = {
            "bytes": len(wire),
            "encode_per_s": round(_rate(enc, message, args.seconds)),
            "decode_per_s": round(_rate(decode, wire, args.seconds)),
        }
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
