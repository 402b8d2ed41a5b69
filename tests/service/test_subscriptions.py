"""Service connections: created, confirmed, scheduled by t, suspended, activated, terminated."""

from __future__ import annotations

import itertools

from ipd.service.subscriptions import (
    SC_COMPONENT_NOT_CAPABLE,
    SC_INVALID_PARAMETER,
    SC_SUCCESSFUL,
    ServiceConnections,
)

REPORTS = [(99, 0x5FF2), (38, 0x4402)]


def _reports(scs: ServiceConnections, t_end: float, dt: float = 0.05) -> list[float]:
    times = []
    k = 0
    while k * dt <= t_end + 1e-12:
        t = k * dt
        times.extend(t for _ in scs.due(t))
        k += 1
    return times


def test_rate_is_capped_at_the_tick_and_reports_follow_t():
    scs = ServiceConnections(20.0, REPORTS)
    confirm, _sc = scs.create(0.0, 99, 0x5FF2, 5.0, 0xFF, "ocu", "127.0.0.1:5000", "opc")
    assert confirm.response_code == SC_SUCCESSFUL and confirm.instance_id == 1
    assert confirm.confirmed_periodic_update_rate_hz == 5.0
    times = _reports(scs, 2.0)
    assert len(times) == 10  # 5 Hz over 2 s
    assert all(b - a > 0.19 for a, b in itertools.pairwise(times))
    fast, _ = scs.create(0.0, 38, 0x4402, 100.0, 0, "ocu2", "127.0.0.1:5001", "raw")
    assert fast.confirmed_periodic_update_rate_hz == 20.0


def test_refusals():
    scs = ServiceConnections(20.0, REPORTS)
    assert scs.create(0.0, 33, 0x5FF2, 5.0, 0, "ocu", "p", "opc")[0].response_code == SC_COMPONENT_NOT_CAPABLE
    assert scs.create(0.0, 99, 0x4444, 5.0, 0, "ocu", "p", "opc")[0].response_code == SC_COMPONENT_NOT_CAPABLE
    assert scs.create(0.0, 99, 0x5FF2, 0.0, 0, "ocu", "p", "opc")[0].response_code == SC_INVALID_PARAMETER


def test_suspend_activate_terminate_only_by_the_subscriber():
    scs = ServiceConnections(20.0, REPORTS)
    confirm, _ = scs.create(0.0, 99, 0x5FF2, 10.0, 0, "ocu", "p", "opc")
    iid = confirm.instance_id
    assert not scs.suspend(0x5FF2, iid, "intruder")
    assert scs.suspend(0x5FF2, iid, "ocu")
    assert _reports(scs, 1.0) == []
    assert scs.activate(1.0, 0x5FF2, iid, "ocu")
    assert list(scs.due(1.0)) == [] and len(list(scs.due(1.1))) == 1
    assert scs.terminate(0x5FF2, iid, "ocu")
    assert not scs.terminate(0x5FF2, iid, "ocu")
    assert scs.snapshot() == []


def test_two_subscribers_get_distinct_instances():
    scs = ServiceConnections(20.0, REPORTS)
    a, _ = scs.create(0.0, 99, 0x5FF2, 1.0, 0, "ocu1", "p1", "opc")
    b, _ = scs.create(0.0, 99, 0x5FF2, 1.0, 0, "ocu2", "p2", "opc")
    again, _ = scs.create(0.5, 99, 0x5FF2, 2.0, 0, "ocu1", "p1", "opc")
    assert a.instance_id != b.instance_id and again.instance_id == a.instance_id
    assert len(scs.snapshot()) == 2


def test_a_report_two_components_provide_is_subscribable_on_both():
    """Report Global Pose comes from the Global Pose Sensor (38) and the IPD (99) (README, Service)."""
    scs = ServiceConnections(20.0, [(99, 0x4402), (38, 0x4402)])
    for component in (99, 38):
        confirm, sc = scs.create(
            0.0, component, 0x4402, 5.0, 0xFF, f"ocu{component}", "127.0.0.1:5000", "raw"
        )
        assert confirm.response_code == SC_SUCCESSFUL and sc.component == component
    assert scs.create(0.0, 33, 0x4402, 5.0, 0xFF, "ocu", "127.0.0.1:5000", "raw")[0].response_code == (
        SC_COMPONENT_NOT_CAPABLE
    )
