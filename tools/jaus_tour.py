"""A long JAUS tour of the Controller on the simulated robot, every tick's outputs to a file.

A refactoring check: run it on the code before a change and after it; the two files must be equal
byte for byte (``cmp``). The tour drives every message the node handles through ``Controller.step``:
malformed, unroutable and unknown datagrams; commands without control; control requests, refusals
and preemption; every query; service connections created, suspended, activated and terminated;
tele-operation and its watchdog; aux actuators; Set Behavior refusals, a duplicate and a climb to
completion; emergency, standby, reset, a replaced behaviour, sensor failure and shutdown.

    .venv/bin/python tools/jaus_tour.py before.jsonl     # on the old code
    .venv/bin/python tools/jaus_tour.py after.jsonl      # on the new code
    cmp before.jsonl after.jsonl
"""

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import jaus_codec as jc
from ipd.core.profile import ANDROS
from ipd.core.stair_geometry import StairParams
from ipd.hardware.sim import SimulatedRobot
from ipd.service.controller import Controller, Inbound

OCU = jc.Address(2, 1, 40, 1)
OCU2 = jc.Address(3, 1, 40, 1)
OCU3 = jc.Address(4, 1, 40, 1)
IPD = jc.Address(1, 1, 99, 1)
PD = jc.Address(1, 1, 33, 1)
GPOS = jc.Address(1, 1, 38, 1)
if len(sys.argv) != 2:
    print("usage: tools/jaus_tour.py OUT.jsonl", file=sys.stderr)
    sys.exit(2)
LINES: list[str] = []  # one JSON object a tick, written at the end
robot = SimulatedRobot(StairParams(7, 11, 3, 0.0), "ascend", ANDROS, seed=4)
c = Controller()
k = 0
seq = 0


def d(m, to=IPD, src=OCU, ack=1, peer="127.0.0.1:4000", framing="opc"):
    global seq
    seq += 1
    return Inbound(
        k * 0.05, jc.encode(m, destination=to, source=src, ack_nak=ack, sequence_number=seq), peer, framing
    )


def tick(*inbox, edit=None, n=1):
    global k
    for i in range(n):
        t = k * 0.05
        f = robot.read(t)
        if edit:
            f = edit(f)
        r = c.step(t, f, list(inbox) if i == 0 else [])
        robot.write(r.command, t)
        LINES.append(
            json.dumps(
                {
                    "k": k,
                    "state": c.state,
                    "cmd": [
                        r.command.linear_x_pct,
                        r.command.rotational_z_pct,
                        r.command.front_track_pct,
                        r.command.rear_track_pct,
                    ],
                    "out": [(o.peer, o.framing, o.data.hex()) for o in r.outbox],
                    "record": r.record,
                },
                default=str,
            )
            + "\n"
        )
        k += 1


def sb(n=1, **p):
    v = {"parameter_1": 7, "parameter_2": 11, "parameter_3": 3, "parameter_5": 0.0, **p}
    pv = sum(1 << (int(x[-1]) - 1) for x, y in v.items() if y is not None)
    return jc.SetBehavior(behavior=n, presence_vector=pv, **v)


def queries():
    qs = [d(jc.QueryComponentStatus(), to=a, ack=0) for a in (IPD, PD, GPOS)]
    qs += [d(jc.QueryComponentControl(), to=a, ack=0) for a in (IPD, PD)]
    qs += [
        d(jc.QueryComponentAuthority(), ack=0),
        d(jc.QueryHeartbeatPulse(), ack=0),
        d(jc.ReportHeartbeatPulse(), ack=0),
    ]
    qs += [d(jc.QueryGlobalPose(), to=a, ack=0) for a in (IPD, GPOS, PD)]
    qs += [d(jc.QueryGlobalPose(presence_vector=0b100000), to=GPOS, ack=0)]
    qs += [d(jc.QueryWrenchEffort(), to=a, ack=0) for a in (PD, IPD)]
    qs += [d(jc.QueryAuxiliaryActuators(), to=a, ack=0) for a in (IPD, PD)]
    qs += [d(jc.QueryBehavior(behavior=b), ack=0) for b in (1, 2, 3)]
    qs += [d(jc.QueryBehavior(behavior=1, presence_vector=0b1010), ack=0)]
    qs += [d(jc.ReportComponentStatus(), ack=0), d(jc.QueryComponentStatus(), ack=1)]
    return qs


tick()
good = jc.encode(jc.QueryComponentStatus(), destination=IPD, source=OCU)
tick(
    Inbound(0.05, b"", "p:1", "raw"),
    Inbound(0.05, good[:10], "p:1", "raw"),
    Inbound(0.05, good[:-1] + b"\0\0", "p:1", "raw"),
    Inbound(
        0.05,
        jc.encode(jc.QueryComponentStatus(), destination=jc.Address(1, 1, 50, 1), source=OCU),
        "p:1",
        "opc",
    ),
    Inbound(
        0.05,
        jc.Header(command_code=0x7777, destination=IPD, source=OCU, data_size=2).pack() + b"ab",
        "p:1",
        "opc",
    ),
)
tick(d(jc.Standby()), d(sb()), d(jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=10.0), to=PD))
tick(*queries())
tick(
    d(jc.RequestComponentControl(authority_code=6), ack=0),
    d(jc.RequestComponentControl(authority_code=6), to=PD, ack=0),
)
tick(
    d(jc.RequestComponentControl(authority_code=5), src=OCU2, peer="p:2"),
    d(jc.RequestComponentControl(authority_code=6), to=GPOS),
)
tick(d(jc.RequestComponentControl(authority_code=9), src=OCU3, peer="p:3", framing="raw"))
tick(d(jc.RequestComponentControl(authority_code=10), ack=0), d(jc.ReleaseComponentControl(), src=OCU2))
tick(d(jc.SetComponentAuthority(authority_code=3)), d(jc.SetComponentAuthority(authority_code=2), to=PD))
tick(d(jc.ReleaseComponentControl(), src=OCU3), d(jc.QueryComponentControl(), ack=0))
tick(*queries())
# service connections
scs = [
    (IPD, 0x4002),
    (IPD, 0x5FF1),
    (IPD, 0x5FF2),
    (IPD, 0x5FF3),
    (IPD, 0x4402),
    (GPOS, 0x4402),
    (PD, 0x4405),
    (PD, 0x4002),
    (IPD, 0x4405),
]
tick(
    *[
        d(
            jc.CreateServiceConnection(
                command_code=code, periodic_update_rate_hz=5.0, presence_vector=0xFFFF
            ),
            to=a,
        )
        for a, code in scs
    ]
)
tick(
    d(jc.CreateServiceConnection(command_code=0x4002, periodic_update_rate_hz=0.0, presence_vector=0)),
    d(
        jc.CreateServiceConnection(command_code=0x4002, periodic_update_rate_hz=50.0, presence_vector=0xFF),
        src=OCU2,
        peer="p:2",
    ),
)
tick(n=10)
tick(
    d(jc.SuspendServiceConnection(command_code=0x4002, instance_id=1)),
    d(jc.SuspendServiceConnection(command_code=0x4002, instance_id=9)),
)
tick(n=5)
tick(
    d(jc.ActivateServiceConnection(command_code=0x4002, instance_id=1)),
    d(jc.ActivateServiceConnection(command_code=0x4002, instance_id=7)),
)
tick(
    d(jc.TerminateServiceConnection(command_code=0x5FF3, instance_id=1)),
    d(jc.TerminateServiceConnection(command_code=0x5FF3, instance_id=1)),
)
tick(n=5)
# teleop
tick(
    d(
        jc.SetWrenchEffort(presence_vector=0b100001, propulsive_linear_x=30.0, propulsive_rotational_z=-10.0),
        to=PD,
    )
)
tick(n=5)
tick(
    d(jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=20.0), to=PD),
    d(jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=20.0)),
)
tick(n=30)
tick(d(jc.SetWrenchEffort(presence_vector=0b100000, propulsive_rotational_z=15.0), to=PD))
tick(n=3)
# aux actuators
tick(
    d(jc.SetAuxiliaryActuators(presence_vector=1, aux_actuator_1=0.1)),
    d(jc.SetAuxiliaryActuators(presence_vector=1 << 4, aux_actuator_5=math.radians(170))),
    d(jc.SetAuxiliaryActuators(presence_vector=0)),
    d(jc.SetAuxiliaryActuators(presence_vector=1 << 4, aux_actuator_5=0.3), to=PD),
)
tick(
    d(
        jc.SetAuxiliaryActuators(
            presence_vector=0b110000, aux_actuator_5=math.radians(20), aux_actuator_6=math.radians(-10)
        )
    )
)
tick(n=10)
tick(d(jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=20.0), to=PD), *queries())
tick(n=150)
tick(d(jc.SetAuxiliaryActuators(presence_vector=0b10000, aux_actuator_5=math.radians(0))))
tick(n=20)
tick(d(jc.SetAuxiliaryActuators(presence_vector=0b100000, aux_actuator_6=math.radians(0))))
tick(n=150)
# set behaviour refusals
tick(
    d(sb(3)),
    d(sb(1, parameter_3=None)),
    d(sb(1, parameter_1=0)),
    d(sb(1, parameter_2=49)),
    d(sb(1, parameter_3=201)),
    d(sb(1, parameter_5=float("nan"))),
    d(sb(1, parameter_5=float("inf"))),
    d(sb(1), to=PD),
    d(sb(2, parameter_1=30)),
)
tick(d(jc.Standby()))
tick(d(sb(1)), d(jc.SetAuxiliaryActuators(presence_vector=1 << 4, aux_actuator_5=0.1)))
tick(d(jc.Resume()), d(jc.Resume()))
# climb, duplicate, queries
tick(d(sb(1, parameter_5=360.0 + 3.0)))
tick(d(sb(1, parameter_5=363.0)), n=5)
tick(*queries())
tick(n=200)
tick(d(jc.SetWrenchEffort(presence_vector=1, propulsive_linear_x=20.0), to=PD), *queries())
for _ in range(40):
    tick(n=50)
    tick(d(jc.QueryBehavior(behavior=1), ack=0))
    if not c.state.startswith("Ready_Executing"):
        break
tick(n=30)
# second climb interrupted by emergency, cleared, descend refusal etc
robot2 = None
tick(d(sb(1, parameter_3=5)))
tick(n=200)
tick(d(jc.SetEmergency(emergency_code=1), src=jc.Address(7, 1, 40, 1), ack=1), d(jc.Standby()))
tick(d(jc.SetEmergency(emergency_code=1)), d(jc.Reset()), d(jc.Resume()), *queries())
tick(d(jc.ClearEmergency()))
tick(d(jc.ClearEmergency()), d(jc.Resume()))
tick(d(sb(2, parameter_3=3)))
tick(n=100)
tick(d(jc.Standby()))
tick(d(jc.Resume()))
tick(d(sb(1, parameter_3=3)))
tick(n=60)
tick(d(sb(2, parameter_3=3)))  # replace a running one
tick(n=60)
tick(d(jc.Reset()))
tick(n=3)
tick(d(sb(1, parameter_3=3)))
tick(n=60)
tick(edit=lambda f: replace(f, compass_age_s=1.0), n=3)
tick(d(jc.Reset()), edit=lambda f: replace(f, compass_age_s=1.0))
tick(n=5)
tick(edit=lambda f: replace(f, faults=("andros:closed",)))
tick(d(jc.Reset()), d(jc.SetEmergency(emergency_code=1)))
tick(d(jc.ClearEmergency()), d(jc.Resume()), d(jc.ReleaseComponentControl()), d(jc.ReleaseComponentControl()))
tick(d(jc.Standby()), d(jc.Shutdown(), ack=1))
tick(d(jc.RequestComponentControl(authority_code=10), ack=0))
tick(d(jc.Shutdown()), *queries())
tick(n=3)
print("ticks", k, "state", c.state, "last_result", c.last_result)
Path(sys.argv[1]).write_text("".join(LINES))
