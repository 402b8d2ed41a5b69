"""Who may command the robot: the ``[jaus] allow`` list.

RA 3.3 has no authentication: once the node is discoverable, anyone on the network could take control
with a high authority code and drive it. The allow-list names source IP networks and JAUS subsystem
IDs. A sender outside it may still query (status, identification, pose) and send Set Emergency (any
OCU may stop the robot), but its commands and control requests are refused and counted. When both
kinds are given, a sender must match both (its IP in a listed network and its subsystem listed): a
subsystem ID alone is whatever the sender writes in its header, the IP is where it really is.
"""

from __future__ import annotations

import ipaddress
from collections.abc import Iterable
from dataclasses import dataclass

from ipd.service.hostport import parse_host_port
from jaus_codec import Address

Network = ipaddress.IPv4Network | ipaddress.IPv6Network


@dataclass(frozen=True)
class AllowList:
    networks: tuple[Network, ...] = ()
    subsystems: frozenset[int] = frozenset()

    def permits(self, peer: str, source: Address) -> bool:
        """True when a datagram from ``peer`` ("host:port") with header source ``source`` may command."""
        if self.networks:
            try:
                ip = ipaddress.ip_address(parse_host_port(peer)[0])
            except ValueError:
                return False
            if not any(ip in net for net in self.networks if net.version == ip.version):
                return False
        return not self.subsystems or source.subsystem in self.subsystems

    def to_json(self) -> list[str | int]:
        return [str(n) for n in self.networks] + sorted(self.subsystems)

    @classmethod
    def parse(cls, entries: Iterable[object]) -> AllowList:
        """Strings are IP networks ("10.0.0.0/8", "192.168.1.7"), integers subsystem IDs 1..254
        (ValueError with a one-line reason)."""
        networks: list[Network] = []
        subsystems: set[int] = set()
        for entry in entries:
            if type(entry) is int:
                if not 1 <= entry <= 254:
                    raise ValueError(f"subsystem ID {entry} is not 1..254")
                subsystems.add(entry)
            elif isinstance(entry, str):
                try:
                    networks.append(ipaddress.ip_network(entry, strict=False))
                except ValueError:
                    raise ValueError(f"{entry!r} is not an IP network") from None
            else:
                raise ValueError(f"{entry!r}: entries are IP networks (strings) or subsystem IDs (integers)")
        return cls(tuple(networks), frozenset(subsystems))
