"""``python -m jaus_codec decode [HEX ...]`` and ``python -m jaus_codec encode`` (issue 2).

decode: one JSON object a line per message (HEX arguments, or one hex message a line on stdin; a
``JAUS01.0`` OPC prefix is accepted and removed). encode: JSON objects one a line on stdin -> hex
lines. A line that fails prints ``{"error": "..."}`` in its place, the rest still go through, and the
exit code is 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable

from jaus_codec.codec import decode, pack
from jaus_codec.framing import unwrap
from jaus_codec.jsonform import from_json, to_json

DESCRIPTION = (
    "Decode JAUS messages (hex, an OPC JAUS01.0 prefix accepted) to JSON lines, or encode JSON lines "
    'to hex. A line that fails prints {"error": ...} in its place and the exit code is 2.'
)


def decode_line(text: str) -> str:
    data = bytes.fromhex(text.strip())
    _framing, message = unwrap(data)
    header, decoded = decode(message)
    return json.dumps(to_json(header, decoded), allow_nan=False)  # NaN is not JSON: an error line


def encode_line(text: str) -> str:
    header, message = from_json(json.loads(text))
    return pack(header, message).hex()


def _run(lines: Iterable[str], handle) -> int:
    status = 0
    for line in lines:
        if not line.strip():
            continue
        try:
            out = handle(line)
        except Exception as exc:  # every failure becomes one error line, never a traceback
            out = json.dumps({"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"})
            status = 2
        sys.stdout.write(out + "\n")
    sys.stdout.flush()
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m jaus_codec", description=DESCRIPTION)
    verbs = parser.add_subparsers(dest="verb", required=True)
    dec = verbs.add_parser("decode", help="hex JAUS messages -> JSON lines")
    dec.add_argument("hex", nargs="*", help="messages as hex (none: read one a line from stdin)")
    verbs.add_parser("encode", help="JSON lines on stdin -> hex lines")
    args = parser.parse_args(argv)
    if args.verb == "decode":
        return _run(args.hex if args.hex else sys.stdin, decode_line)
    return _run(sys.stdin, encode_line)


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        raise SystemExit(130) from None
