"""Discovery through the pure controller: heartbeats from the tick's time, identification at every
level, configuration, services that match what the controller really accepts, configuration events,
the allow-list, and ACK/NAK echoes of the bytes received."""

from __future__ import annotations

import struct

import pytest

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.access import AllowList
from ipd.service.controller import Controller, Inbound
from ipd.service.discovery import COMPONENT_SERVICES, CORE_SERVICE, DiscoveryConfig, Identity, Peer
from jaus_codec import dynamic as dyn

NM = jc.Address(2, 1, 1, 1)  # an OpenJAUS node manager
OCU = jc.Address(2, 1, 32, 1)
IPD_NM = jc.Address(1, 1, 1, 1)  # the node manager address ipd answers for
IPD = jc.Address(1, 1, 99, 1)
PD = jc.Address(1, 1, 33, 1)
NM_PEER = "10.0.0.2:3794"
STAIRS = StairParams(7, 11, 12, 0.0)


class Node:
    def __init__(self, config: DiscoveryConfig | None = None, allow: AllowList | None = None) -> None:
        self.robot = SimulatedRobot(STAIRS, "ascend", ANDROS, seed=0)
        self.c = Controller(discovery=config or DiscoveryConfig(), allow=allow)
        self.k = 0

    def tick(self, *inbox: Inbound):
        t = self.k * ANDROS.tick_s
        result = self.c.step(t, self.robot.read(t), list(inbox))
        self.robot.write(result.command, t)
        self.k += 1
        return result


def msg(message, to=IPD_NM, source=NM, peer=NM_PEER, framing="judp", ack=0) -> Inbound:
    return Inbound(0.0, jc.encode(message, destination=to, source=source, ack_nak=ack), peer, framing)


def sent(result, cls=None) -> list[tuple[str, str, jc.Header, jc.Message]]:
    out = [(o.peer, o.framing, *jc.decode(o.data)) for o in result.outbox]
    return [x for x in out if cls is None or isinstance(x[3], cls)]


def test_heartbeats_once_a_second_from_the_ticks_time_to_peers_and_multicast():
    node = Node(
        DiscoveryConfig(
            peers=(Peer.parse("10.0.0.9:3794"), Peer.parse("judp://10.0.0.8:3794")), multicast=True
        )
    )
    pulses = [(node.k, sent(node.tick(), jc.ReportHeartbeatPulse)) for _ in range(61)]
    ticks = [k for k, p in pulses if p]
    assert ticks == [0, 20, 40, 60]  # t = 0, 1, 2, 3 s at 20 Hz
    first = pulses[0][1]
    assert {(peer, framing) for peer, framing, _, _ in first} == {
        ("224.1.0.1:3794", "opc"),
        ("224.1.0.1:3794", "judp"),
        ("10.0.0.9:3794", "opc"),  # framing unknown until heard: both
        ("10.0.0.9:3794", "judp"),
        ("10.0.0.8:3794", "judp"),
    }
    for _, _, header, _ in first:  # from the node manager address ipd answers for, to every node manager
        assert header.source == IPD_NM and header.destination == jc.Address(255, 255, 1, 1)


def test_heartbeats_are_deterministic_and_replayable():
    runs = []
    for _ in range(2):
        node = Node(DiscoveryConfig(peers=(Peer.parse("10.0.0.9:3794"),)))
        runs.append([o.data for _ in range(45) for o in node.tick().outbox])
    assert runs[0] == runs[1] and len(runs[0]) == 6  # 3 pulses x 2 framings


def test_a_node_manager_heard_from_gets_heartbeats_in_its_framing():
    node = Node()
    assert sent(node.tick()) == []  # loopback default: no multicast, no peers, nothing unasked
    node.tick(msg(jc.ReportHeartbeatPulse(), to=jc.Address(255, 255, 1, 1)))
    for _ in range(18):  # ticks 2..19; tick 20 is t = 1 s
        node.tick()
    pulses = sent(node.tick(), jc.ReportHeartbeatPulse)
    assert [(p, f) for p, f, _, _ in pulses] == [(NM_PEER, "judp")]


@pytest.mark.parametrize(
    ("query_type", "to", "expected"),
    [
        (dyn.IDENTIFY_SUBSYSTEM, IPD_NM, (2, 10001, "Andros")),
        (dyn.IDENTIFY_NODE, IPD_NM, (3, 40001, "IPD node")),
        (dyn.IDENTIFY_COMPONENT, PD, (4, 0, "Primitive Driver")),
        (dyn.IDENTIFY_COMPONENT, jc.Address(1, 1, 38, 1), (4, 0, "Global Pose Sensor")),
        (dyn.IDENTIFY_COMPONENT, IPD, (4, 0, "Intelligent Primitive Driver")),
    ],
)
def test_identification_by_query_type(query_type, to, expected):
    node = Node()
    result = node.tick(msg(jc.QueryIdentification(query_type=query_type), to=to))
    [(peer, framing, header, report)] = sent(result, jc.ReportIdentification)
    assert (peer, framing) == (NM_PEER, "judp")  # back to the sender, in its framing
    assert header.source == to and header.destination == NM
    assert (report.query_type, report.type, report.identification) == expected


def test_names_come_from_the_config_and_system_identity_is_not_answered():
    node = Node(DiscoveryConfig(identity=Identity("Andros F6A", "rear node", {99: "stair climber"})))
    got = {
        qt: sent(node.tick(msg(jc.QueryIdentification(query_type=qt), to=IPD)), jc.ReportIdentification)
        for qt in (1, 2, 3, 4)
    }
    assert got[1] == []  # system identity: OpenJAUS does not answer it either
    assert [r.identification for q in (2, 3, 4) for *_, r in got[q]] == [
        "Andros F6A",
        "rear node",
        "stair climber",
    ]


def test_configuration_at_subsystem_and_node_level():
    node = Node()
    expected = (dyn.NodeConfiguration(1, tuple(dyn.ComponentInstance(c, 1) for c in (33, 38, 99))),)
    for field in (dyn.CONFIGURATION_SUBSYSTEM, dyn.CONFIGURATION_NODE):
        [(_, _, header, report)] = sent(
            node.tick(msg(jc.QueryConfiguration(query_field=field))), jc.ReportConfiguration
        )
        assert report.nodes == expected and header.source == IPD_NM


def test_another_subsystems_or_nodes_addresses_are_not_answered():
    node = Node()
    for to in (
        jc.Address(3, 1, 1, 1),
        jc.Address(1, 2, 1, 1),
        jc.Address(1, 1, 50, 1),
        jc.Address(1, 1, 1, 2),
    ):
        result = node.tick(msg(jc.QueryIdentification(query_type=2), to=to))
        assert sent(result) == [] and node.c.counters["unroutable"] >= 1


def test_report_services_lists_what_the_controller_accepts():
    node = Node()
    for component, address in ((33, PD), (38, jc.Address(1, 1, 38, 1)), (99, IPD)):
        [(*_, report)] = sent(node.tick(msg(jc.QueryServices(), to=address)), jc.ReportServices)
        assert report.services == (CORE_SERVICE, COMPONENT_SERVICES[component])
    [(*_, nm_report)] = sent(node.tick(msg(jc.QueryServices())), jc.ReportServices)
    assert nm_report.services == (CORE_SERVICE,)


def _probe(code: int, pv: int) -> jc.Message:
    """The smallest valid message with this code and presence vector."""
    cls, extra = jc.messages.message_class(code)
    kwargs = dict(extra)
    if "presence_vector" in cls.FIELD_NAMES:
        kwargs["presence_vector"] = pv
        for bit, spec in enumerate(cls.LAYOUT.fields):
            if pv >> bit & 1 and spec.name != "presence_vector":
                kwargs[spec.name] = 1 if spec.fmt in "BHI" else 0.0
    if cls is jc.SetBehavior:
        kwargs.update(parameter_1=7, parameter_2=11, parameter_3=12, parameter_5=0.0)
    return cls(**kwargs)


@pytest.mark.parametrize("component", [33, 38, 99])
def test_every_listed_input_is_handled_and_every_listed_output_can_come_back(component):
    """The services table cannot drift from the controller: every input it lists for a component
    gets an answer or an ACK (not 'unsupported' / 'not a command this component accepts')."""
    address = jc.Address(1, 1, component, 1)
    node = Node()
    node.tick(msg(jc.RequestComponentControl(authority_code=6), to=address, source=OCU))
    outputs = set()
    for service in (CORE_SERVICE, COMPONENT_SERVICES[component]):
        for m in service.inputs:
            if m.command_code in (
                0x0002,
                0x0003,
                0x0005,
                0x0006,
            ):  # Shutdown, Standby, Reset, Emergency: lifecycle
                continue
            probe = _probe(m.command_code, m.presence_vector)
            before = dict(node.c.counters)
            result = node.tick(msg(probe, to=address, source=OCU, ack=1))
            reasons = [e.get("reason", "") for e in result.record["events"] if e["event"] == "refused"]
            assert "not a command this component accepts" not in reasons, (hex(m.command_code), reasons)
            assert node.c.counters["unsupported"] == before.get("unsupported", 0), hex(m.command_code)
            outputs |= {h.command_code for *_, h, _ in sent(result) if h.ack_nak == 0}  # not the echoes
    listed = {m.command_code for s in (CORE_SERVICE, COMPONENT_SERVICES[component]) for m in s.outputs}
    own = {m.command_code for m in COMPONENT_SERVICES[component].outputs}
    assert own <= outputs  # what it says it reports, it reports
    assert outputs <= listed  # and it sends nothing it does not list


def test_create_event_confirmed_and_an_event_only_on_change():
    node = Node()
    create = jc.CreateEvent(
        presence_vector=0x80, request_id=4, report_message_code=0x4B01, query_message=b"\x02"
    )
    [(_, _, header, confirm)] = sent(node.tick(msg(create)), jc.ConfirmEventRequest)
    assert (confirm.request_id, confirm.message_code, confirm.response_code) == (4, 0x4B01, 0)
    assert header.source == IPD_NM and header.destination == NM
    again = sent(node.tick(msg(create)), jc.ConfirmEventRequest)[0][3]
    assert again.event_id == confirm.event_id  # the same subscriber asking again: the same event
    quiet = [sent(node.tick(), jc.Event) for _ in range(100)]
    assert not any(quiet)  # the configuration does not change while the node runs
    node.tick(msg(jc.RequestComponentControl(authority_code=6), to=IPD, source=OCU))
    [(peer, framing, h, event)] = sent(node.tick(msg(jc.Shutdown(), to=IPD, source=OCU)), jc.Event)
    assert (peer, framing, h.destination, event.event_id) == (NM_PEER, "judp", NM, confirm.event_id)
    report = jc.decode_message(jc.Header(command_code=event.report_message_code), event.report_data)
    assert report == jc.ReportConfiguration(nodes=())  # the node is gone


def test_create_event_for_other_reports_is_refused_and_cancel_ends_an_event():
    node = Node()
    other = jc.CreateEvent(report_message_code=0x4402, query_message=b"\xff\x00")
    assert (
        sent(node.tick(msg(other)), jc.ConfirmEventRequest)[0][3].response_code
        == dyn.EVENT_MESSAGE_UNSUPPORTED
    )
    bad = jc.CreateEvent(report_message_code=0x4B01, query_message=b"\x07")
    assert sent(node.tick(msg(bad)), jc.ConfirmEventRequest)[0][3].response_code == dyn.EVENT_INVALID
    good = jc.CreateEvent(report_message_code=0x4B01, query_message=b"\x03")
    event_id = sent(node.tick(msg(good)), jc.ConfirmEventRequest)[0][3].event_id
    node.tick(msg(jc.CancelEvent(message_code=0x2B01, event_id=event_id), source=OCU))  # not its event
    assert node.c.discovery.events
    node.tick(msg(jc.CancelEvent(message_code=0x2B01, event_id=event_id)))
    assert node.c.discovery.events == {}


def test_ack_nak_echoes_the_received_bytes():
    # Rotational Z 0xE001 (a negative scaled value): a decode -> encode would echo 0xE002.
    node = Node()
    node.tick(msg(jc.RequestComponentControl(authority_code=6), to=PD, source=OCU))
    data = struct.pack("<Hhh", 0b100001, 0, -8191)
    wire = (
        jc.Header(command_code=0x0405, destination=PD, source=OCU, ack_nak=1, data_size=len(data)).pack()
        + data
    )
    out = node.tick(Inbound(0.0, wire, NM_PEER, "opc")).outbox
    [ack] = [o.data for o in out if jc.decode_header(o.data).ack_nak == 3]
    assert ack[16:] == data and ack[20:22] == b"\x01\xe0"
    assert jc.decode_header(ack).source == PD and jc.decode_header(ack).destination == OCU


def test_allow_list_refuses_commands_but_not_queries_or_emergency():
    node = Node(allow=AllowList.parse(["10.0.0.0/24", 2]))
    stranger = "192.168.7.7:3794"
    r = node.tick(msg(jc.RequestComponentControl(authority_code=6), to=IPD, source=OCU, peer=stranger, ack=1))
    assert [h.ack_nak for *_, h, m in sent(r) if isinstance(m, jc.RequestComponentControl)] == [2]
    assert node.c.counters["not_allowed"] == 1 and node.c.control[99].controller is None
    r = node.tick(msg(jc.QueryComponentStatus(), to=IPD, source=OCU, peer=stranger))
    assert sent(r, jc.ReportComponentStatus)
    node.tick(msg(jc.SetEmergency(), to=IPD, source=OCU, peer=stranger))
    node.tick()
    assert node.c.state == "Emergency"
    wrong_subsystem = jc.Address(3, 1, 32, 1)
    node.tick(
        msg(jc.RequestComponentControl(authority_code=6), to=PD, source=wrong_subsystem, peer="10.0.0.5:3794")
    )
    assert node.c.counters["not_allowed"] == 2
    node.tick(msg(jc.RequestComponentControl(authority_code=6), to=PD, source=OCU, peer="10.0.0.5:3794"))
    assert node.c.control[33].controller == OCU


def test_allow_list_parsing():
    allow = AllowList.parse(["10.0.0.0/8", "192.168.1.7", 5])
    assert allow.permits("10.1.2.3:1", jc.Address(5, 1, 1, 1))
    assert not allow.permits("10.1.2.3:1", jc.Address(6, 1, 1, 1))
    assert not allow.permits("[::1]:3794", jc.Address(5, 1, 1, 1))
    for bad in ("10.0.0.0/33", 0, 300, 1.5, "host.example"):
        with pytest.raises(ValueError):
            AllowList.parse([bad])


def test_discovery_config_round_trips_through_the_trace_header():
    config = DiscoveryConfig(Identity("A", "B", {33: "C"}), (Peer.parse("judp://[fe80::1]:3794"),), True)
    assert DiscoveryConfig.from_json(config.to_json()) == config
    for bad in ("tcp://1.2.3.4:3794", "1.2.3.4", "1.2.3.4:99999"):
        with pytest.raises(ValueError):
            Peer.parse(bad)
