"""Percepts for the behaviour-tree tests, importable by name (``conftest`` is not: another test
folder's conftest shadows it when the suites are collected together)."""

from __future__ import annotations

import dataclasses
import typing

try:
    from ipd.core.perception import Percepts
except ImportError:  # the sensor pipeline not built yet: a stand-in with the promised fields

    @dataclasses.dataclass(frozen=True, slots=True)
    class Percepts:  # type: ignore[no-redef]
        t: float
        heading_deg: float | None
        pitch_deg: float | None
        track_front_deg: float | None
        track_rear_deg: float | None
        ir_front_in: float | None
        ir_rear_in: float | None
        d2_front: float
        d2_rear: float
        step_count: int
        step_event: int
        end_of_world: bool
        stale: tuple[str, ...]


def make_percepts(**kw: typing.Any) -> Percepts:
    base = dict(
        t=0.0,
        heading_deg=0.0,
        pitch_deg=0.0,
        track_front_deg=0.0,
        track_rear_deg=0.0,
        ir_front_in=5.0,
        ir_rear_in=5.0,
        d2_front=0.0,
        d2_rear=0.0,
        step_count=0,
        step_event=0,
        end_of_world=False,
        stale=(),
    )
    base.update(kw)
    fields = {f.name for f in dataclasses.fields(Percepts)}
    return Percepts(**{k: v for k, v in base.items() if k in fields})
