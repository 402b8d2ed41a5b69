"""``python -m jaus_codec`` run as a subprocess, good and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jaus_codec as jc

ROOT = Path(__file__).resolve().parents[2]


def _run(*args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "jaus_codec", *args],
        input=stdin,
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
        check=False,
    )


ISSUE_EXAMPLE = {
    "message": "SetWrenchEffort",
    "header": {"priority": 6, "destination": {"subsystem": 1, "node": 1, "component": 33, "instance": 1}},
    "fields": {"presence_vector": 1, "propulsive_linear_x": 33.3, "propulsive_rotational_z": 10.0},
}


def test_encode_then_decode() -> None:
    enc = _run("encode", stdin=json.dumps(ISSUE_EXAMPLE) + "\n")
    assert enc.returncode == 0, enc.stderr
    hex_line = enc.stdout.strip()
    # The presence vector decides: propulsive_rotational_z is given but not on the wire.
    assert hex_line == "0602050401210101000000000400000001009f2a"
    dec = _run("decode", hex_line)
    assert dec.returncode == 0, dec.stderr
    obj = json.loads(dec.stdout)
    assert obj["message"] == "SetWrenchEffort"
    assert obj["header"]["command_code"] == 1029 and obj["header"]["data_size"] == 4
    assert obj["header"]["destination"] == {"subsystem": 1, "node": 1, "component": 33, "instance": 1}
    assert set(obj["fields"]) == {"presence_vector", "propulsive_linear_x"}
    assert abs(obj["fields"]["propulsive_linear_x"] - 33.3) < 0.01


def test_decode_reads_stdin_and_reports_bad_lines() -> None:
    good = jc.encode(jc.SetBehavior(behavior=2, parameter_3=12, parameter_5=45.0)).hex()
    opc = (b"JAUS01.0" + jc.encode(jc.Standby())).hex()
    unknown = (jc.Header(command_code=0xD000, data_size=2).pack() + b"\xab\xcd").hex()
    lines = [good, "not hex", "0602", opc, unknown, ""]
    result = _run("decode", stdin="\n".join(lines) + "\n")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    out = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(out) == 5
    assert out[0]["message"] == "SetBehavior" and out[0]["fields"]["behavior"] == 2
    assert out[0]["fields"]["parameter_3"] == 12 and out[0]["fields"]["parameter_5"] == 45.0
    assert set(out[1]) == {"error"} and set(out[2]) == {"error"}
    assert out[3]["message"] == "Standby" and out[3]["fields"] == {}
    assert out[4] == {**out[4], "message": "Unknown", "fields": {"data_hex": "abcd"}}


def test_encode_bad_lines_keep_going() -> None:
    lines = [
        "{not json",
        json.dumps({"message": "NoSuchMessage"}),
        json.dumps({"message": "SetWrenchEffort", "fields": {"bogus": 1}}),
        json.dumps({"message": "SetWrenchEffort", "fields": {"propulsive_linear_x": "x"}}),
        json.dumps({"message": "Standby", "header": {"data_size": 3}}),
        json.dumps([1, 2]),
        json.dumps({"message": "Unknown", "header": {"command_code": 19200}, "fields": {"data_hex": "abcd"}}),
        json.dumps({"message": "QueryBehavior", "header": {"command_code": 0x3FF4}}),
    ]
    result = _run("encode", stdin="\n".join(lines) + "\n")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    out = result.stdout.splitlines()
    assert len(out) == len(lines)
    for line in out[:6]:
        assert set(json.loads(line)) == {"error"}
    assert out[6] == (jc.Header(command_code=19200, data_size=2).pack() + b"\xab\xcd").hex()
    _, query = jc.decode(bytes.fromhex(out[7]))
    assert isinstance(query, jc.QueryBehavior) and query.behavior == 3


def test_usage_error_exit_2() -> None:
    result = _run()
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_bench_prints_one_json_object() -> None:
    result = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "bench_codec.py"), "--seconds", "0.05"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        check=True,
    )
    figures = json.loads(result.stdout)
    for case in ("SetWrenchEffort", "ReportGlobalPose", "SetBehavior1"):
        assert figures[case]["encode_per_s"] > 0 and figures[case]["decode_per_s"] > 0
