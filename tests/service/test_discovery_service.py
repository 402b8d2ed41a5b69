"""``ipd run`` over real UDP: heartbeats to a configured peer, the three framings on one port, answered
in kind, and what the log says about multicast and the allow-list."""

from __future__ import annotations

import socket

from service_harness import WALL_TIMEOUT_S, ServiceProcess, wait_for

import jaus_codec as jc
from ipd.service.trace import read_trace
from jaus_codec import framing

NM = jc.Address(2, 1, 1, 1)
IPD_NM = jc.Address(1, 1, 1, 1)


def _peer_socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(WALL_TIMEOUT_S)
    return s


def _receive(s: socket.socket, want: type[jc.Message]) -> tuple[framing.Framing, jc.Header, jc.Message]:
    while True:
        datagram, _ = s.recvfrom(65536)
        kind, data = framing.unwrap(datagram)
        header, message = jc.decode(data)
        if isinstance(message, want):
            return kind, header, message


def test_heartbeats_to_a_judp_peer_and_answers_in_each_framing(tmp_path):
    peer = _peer_socket()
    port = peer.getsockname()[1]
    service = ServiceProcess(tmp_path, "--peer", f"judp://127.0.0.1:{port}", speed=5.0)
    try:
        kind, header, _ = _receive(peer, jc.ReportHeartbeatPulse)
        assert kind is framing.Framing.JUDP
        assert header.source == IPD_NM and header.destination == jc.Address(255, 255, 1, 1)
        query = jc.encode(jc.QueryIdentification(query_type=2), destination=IPD_NM, source=NM)
        for kind in framing.Framing:
            peer.sendto(framing.wrap(query, kind), service.to)
            got, header, report = _receive(peer, jc.ReportIdentification)
            assert got is kind and report.identification == "Andros" and header.destination == NM
    finally:
        assert service.stop() == 0
        peer.close()
    log = service.log_lines()
    assert [line["event"] for line in log].count("no_multicast") == 1  # a loopback bind says so, once
    assert not any(line["event"] == "no_allow_list" for line in log)
    header_line = next(iter(read_trace(service.trace)))
    assert header_line["discovery"]["peers"] == [f"judp://127.0.0.1:{port}"]


def test_malformed_judp_is_counted_and_dropped(tmp_path):
    service = ServiceProcess(tmp_path, speed=5.0)
    s = _peer_socket()
    try:
        s.sendto(bytes([1, 0, 0, 0, 200]) + b"short", service.to)  # length 200, 5 bytes follow
        ocu = service.ocu()
        wait_for(lambda: ocu.query(jc.QueryComponentStatus(), 99, jc.ReportComponentStatus), "a status reply")
    finally:
        assert service.stop() == 0
        s.close()
    # Dropped by the service before the tick, and counted on the next tick line (docs/trace_format.md).
    dropped = [t["inbound_dropped"] for t in service.ticks() if t.get("inbound_dropped")]
    assert sum(d.get("malformed", 0) for d in dropped) >= 1


def test_a_non_loopback_bind_without_an_allow_list_warns_once(tmp_path):
    service = ServiceProcess(tmp_path, speed=5.0, bind="0.0.0.0:0")
    try:
        ocu = service.ocu()
        wait_for(lambda: ocu.query(jc.QueryComponentStatus(), 99, jc.ReportComponentStatus), "a status reply")
    finally:
        assert service.stop() == 0
    events = [line["event"] for line in service.log_lines()]
    assert events.count("no_allow_list") == 1
