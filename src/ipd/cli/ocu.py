"""``ipd ocu``: the operator console, a terminal OCU on Textual (see :mod:`ipd.ocu.console`).

It talks to the service over JAUS UDP like ``ipd send`` (same client, same defaults) and reads the
service's status page (``ipd run --http``) for the tree and the measured flipper angles.
"""

from __future__ import annotations

import argparse

from ipd.cli import UsageError
from ipd.cli import args as kinds

DEFAULT_STAIRS = "7,11,12,0"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--to", default="127.0.0.1:3794", metavar="HOST:PORT", help="the service (default 127.0.0.1:3794)"
    )
    page = p.add_mutually_exclusive_group()
    page.add_argument(
        "--http",
        default="127.0.0.1:8080",
        metavar="HOST:PORT",
        help="the service's status page, for the tree (default 127.0.0.1:8080)",
    )
    page.add_argument("--no-http", action="store_true", help="JAUS only: no tree view")
    p.add_argument("--from", dest="source", default="2.1.40.1", metavar="S.N.C.I", help="our JAUS address")
    p.add_argument("--node", default="1.1.1", metavar="SUBSYSTEM.NODE.INSTANCE", help="the robot's node")
    p.add_argument(
        "--authority", type=kinds.byte, default=6, help="authority code for Request Component Control"
    )
    p.add_argument("--timeout", type=kinds.duration_s, default=2.0, help="seconds to wait for a reply")
    p.add_argument(
        "--stairs",
        metavar="RISE,RUN,STEPS,HEADING",
        type=kinds.whole_inch_stairs,
        default=DEFAULT_STAIRS,
        help=f"Set Behavior parameters for the ascend/descend keys; default {DEFAULT_STAIRS}",
    )
    p.add_argument(
        "--poll", type=kinds.duration_s, default=0.5, help="seconds between two polls of the robot"
    )


def run(args: argparse.Namespace) -> int:
    from ipd.ocu.client import OcuClient
    from ipd.ocu.console import JausLink, OcuApp
    from ipd.service.hostport import parse_host_port
    from ipd.service.node import parse_address

    try:
        host, port = parse_host_port(args.to)
        source = parse_address(args.source)
        node = tuple(int(x) for x in args.node.split("."))
        if len(node) != 3 or not all(0 <= v <= 255 for v in node):
            raise ValueError(f"--node wants SUBSYSTEM.NODE.INSTANCE, got {args.node!r}")
        url = None
        if not args.no_http:
            h_host, h_port = parse_host_port(args.http)
            url = f"http://{f'[{h_host}]' if ':' in h_host else h_host}:{h_port}/status"
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    stairs = args.stairs  # ipd.cli.args.whole_inch_stairs: sent as Set Behavior, whole inches
    try:
        client = OcuClient((host, port), source, node, args.authority, "opc", args.timeout)  # type: ignore[arg-type]
    except OSError as exc:
        raise UsageError(f"--to {args.to}: {exc.strerror or exc}") from None
    app = OcuApp(JausLink(client, url), stairs, args.poll, target=f"JAUS {args.to}")  # type: ignore[arg-type]
    app.run()
    return 0
