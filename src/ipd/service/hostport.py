"""``HOST:PORT``: the one way a network address is read and written (``--bind``, ``--to``,
``--http``, ``[jaus] bind``, ``peers``, the peers of datagrams). An IPv6 host is written in
brackets, ``[::1]:3794``, and read with or without them."""

from __future__ import annotations


def parse_host_port(text: str, lowest_port: int = 0) -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port); raises ValueError with a one-line reason. ``lowest_port``:
    0 where the port may be left to the system (a bind), 1 where it names a listener (a peer)."""
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise ValueError(f"expected HOST:PORT, got {text!r}")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"port {port!r} is not a number in {text!r}") from None
    if not lowest_port <= number <= 65535:
        raise ValueError(f"port {number} is out of range {lowest_port}..65535 in {text!r}")
    return host.strip("[]"), number


def host_port_text(host: str, port: int) -> str:
    """(host, port) -> ``HOST:PORT``, an IPv6 host in brackets."""
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
