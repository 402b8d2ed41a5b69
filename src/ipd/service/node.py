"""The JAUS node: which components it hosts and how a message finds one (routing by destination).

One node (default subsystem 1, node 1, instance 1) hosts three components, their IDs as JAUS RA 3.3
assigns them (OpenJAUS 3.3 ``jausComponent.h``): the Primitive Driver (33), the Global Pose Sensor
(38) and the Intelligent Primitive Driver (99, thesis 3.1). A message is delivered when its
destination names this subsystem and node (or the broadcast value 255), a hosted component, and
this instance (or 255); anything else is not for this node and gets no reply.
"""

from __future__ import annotations

from dataclasses import dataclass

from jaus_codec import Address

PRIMITIVE_DRIVER = 33  # RA 3.3 / OpenJAUS JAUS_PRIMITIVE_DRIVER
GLOBAL_POSE_SENSOR = 38  # RA 3.3 / OpenJAUS JAUS_GLOBAL_POSE_SENSOR
IPD = 99  # thesis 3.1: "assigned the component identification number of 99"
BROADCAST = 255

COMPONENT_NAMES = {PRIMITIVE_DRIVER: "PrimitiveDriver", GLOBAL_POSE_SENSOR: "GlobalPoseSensor", IPD: "IPD"}


@dataclass(frozen=True, slots=True)
class Node:
    """The node's place in the JAUS system and the components it hosts."""

    subsystem: int = 1
    node: int = 1
    instance: int = 1
    components: tuple[int, ...] = (PRIMITIVE_DRIVER, GLOBAL_POSE_SENSOR, IPD)

    def address(self, component: int) -> Address:
        return Address(self.subsystem, self.node, component, self.instance)

    @property
    def ipd(self) -> Address:
        return self.address(IPD)

    def route(self, destination: Address) -> int | None:
        """The hosted component a message for ``destination`` goes to, or None."""
        if destination.subsystem not in (self.subsystem, BROADCAST):
            return None
        if destination.node not in (self.node, BROADCAST):
            return None
        if destination.instance not in (self.instance, BROADCAST):
            return None
        return destination.component if destination.component in self.components else None


def parse_address(text: str) -> Address:
    """``SUBSYSTEM.NODE.COMPONENT.INSTANCE`` -> Address (ValueError with a one-line reason)."""
    parts = text.split(".")
    if len(parts) != 4:
        raise ValueError(f"expected SUBSYSTEM.NODE.COMPONENT.INSTANCE, got {text!r}")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise ValueError(f"address parts must be numbers in {text!r}") from None
    if not all(0 <= v <= 255 for v in values):
        raise ValueError(f"address parts must be 0..255 in {text!r}")
    return Address(*values)
