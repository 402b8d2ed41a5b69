"""Issue 14, items 4, 5 and 8: every number a user gives is checked once (``ipd.cli.args``), every
output path follows one rule, and no verb answers bad input with a traceback or invalid JSON.

The named cases run ``ipd`` as a subprocess; the property tests drive every verb's parser in-process
(``ipd.cli.parse`` / ``ipd.cli.main``) with arbitrary strings and numbers.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ipd import cli as ipd_cli
from ipd.cli import args as kinds
from ipd.observe.plot import unwrap_deg

IPD = [sys.executable, "-m", "ipd"]


def ipd(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*IPD, *args], capture_output=True, text=True, timeout=timeout)


def strict_json(text: str) -> Any:
    """json.loads that refuses NaN and infinities (not JSON, though Python writes them)."""

    def refuse(name: str) -> Any:
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def one_line_error(done: subprocess.CompletedProcess[str], names: str) -> None:
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1, done.stderr
    assert names in done.stderr, done.stderr


SIM = ["sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0"]
SEND = ["send", "--to", "127.0.0.1:9", "--timeout", "0.2"]


# ------------------------------------------------------------------------- the cases the issue lists
@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "nan"], "--heading"),
        (["sim", "ascend", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "inf"], "--heading"),
        (["sim", "ascend", "--rise", "nan", "--run", "11", "--steps", "3", "--heading", "0"], "--rise"),
        ([*SIM, "--max-time", "nan"], "--max-time"),
        ([*SIM, "--max-time", "-5"], "--max-time"),
        ([*SIM, "--slip", "yaw:1:nan"], "--slip"),
        ([*SIM, "--start-heading", "nan"], "--start-heading"),
        ([*SIM, "--seed", "-1"], "--seed"),
        ([*SIM, "--record", "x.json"], "unknown suffix .json"),
        (["sim", "ascend", "--rise", "7", "--run", "11", "--steps", "999", "--heading", "0"], "999 steps"),
        (["run", "--stairs", "7,11,12,nan"], "--stairs"),
        (["run", "--seed", "-1"], "--seed"),
        (["run", "--speed", "inf"], "--speed"),
        (["run", "--speed", "nan"], "--speed"),
        (["run", "--speed", "0"], "--speed"),
        (["run", "--dropout", "ir@5+-1"], "--dropout"),
        (["run", "--trace-max-bytes", "100"], "--trace-max-bytes"),
        (["run", "--bind", "127.0.0.1:99999"], "port 99999 is out of range"),
        (
            [
                *SEND,
                "set-behavior",
                "1",
                "--rise",
                "7",
                "--run",
                "11",
                "--steps",
                "99999999999",
                "--heading",
                "0",
            ],
            "--steps",
        ),
        (
            [*SEND, "set-behavior", "1", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "nan"],
            "--heading",
        ),
        (
            [*SEND, "set-behavior", "9", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0"],
            "behavior",
        ),
        ([*SEND, "set-aux", "--front-deg", "nan"], "--front-deg"),
        ([*SEND, "wrench", "--linear", "nan"], "--linear"),
        ([*SEND, "wrench", "--linear", "101"], "--linear"),
        ([*SEND, "query-status", "--component", "300"], "--component"),
        (["send", "--timeout", "-1", "query-status"], "--timeout"),
        ([*SEND, "subscribe", "status", "--rate", "inf"], "--rate"),
        (["sim-devices", "--heading", "nan"], "--heading"),
        (["replay", "x.jsonl", "--until", "-5"], "--until"),
        (["plot", "x.jsonl", "-o", "x.png", "--dpi", "0"], "--dpi"),
        (["dot", "--behavior", "ascend", "--stairs", "7,11,inf,0"], "--stairs"),
        (["campaign", "--runs", "1", "--seed", "-1"], "--seed"),
        (["campaign", "--runs", "1", "--seed", "0", "--slip-rate", "nan"], "--slip-rate"),
        (
            ["campaign", "--runs", "1", "--seed", "0", "--out", "/etc/passwd/sub"],
            "/etc/passwd is not a folder",
        ),
        (["ocu", "--stairs", "7,11,12,nan"], "--stairs"),
        (["ocu", "--poll", "0"], "--poll"),
    ],
)
def test_a_bad_number_is_one_line_and_exit_2(argv, names, tmp_path):
    one_line_error(subprocess.run([*IPD, *argv], capture_output=True, text=True, cwd=tmp_path), names)


def test_stairs_csv_with_inf_and_a_bad_byte_name_their_row(tmp_path):
    csv = tmp_path / "ir.csv"
    csv.write_text("t,front_adc,rear_adc\n0.0,80,80\n0.05,inf,80\n")
    one_line_error(ipd("stairs", str(csv)), "row 3")
    csv.write_bytes(b"t,front_adc,rear_adc\n0.0,80,80\n0.05,8\xff0,80\n0.1,80,80\n")
    one_line_error(ipd("stairs", str(csv)), "row 3")


def test_config_file_errors_name_the_key(tmp_path):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(bytes(range(256)))
    one_line_error(ipd("run", "--config", str(binary)), "not a text file")
    bind = tmp_path / "bind.toml"
    bind.write_text("[jaus]\nbind = 5\n")
    one_line_error(ipd("run", "--config", str(bind)), "jaus.bind")
    port = tmp_path / "port.toml"
    port.write_text('[jaus]\nbind = "127.0.0.1:99999"\n')
    one_line_error(ipd("run", "--config", str(port)), "port 99999 is out of range 0..65535")


def test_a_raw_log_heading_of_1e308_is_refused_with_its_line(tmp_path):
    log = tmp_path / "raw.csv"
    head = "t,ir_front_adc,ir_rear_adc,dwt_front_v,dwt_rear_v,heading_deg\n"
    log.write_text(head + "0.0,80,80,2.3,2.3,0\n0.05,80,80,2.3,2.3,1e308\n")
    one_line_error(
        ipd("replay", str(log), "--behavior", "ascend", "--stairs", "7,11,3,0"), "raw.csv:3: heading_deg"
    )


def test_sim_json_is_valid_json_and_rise_nan_is_refused():
    done = ipd(*SIM, "--max-time", "2", "--json")
    assert done.returncode in (0, 1)
    assert strict_json(done.stdout)["direction"] == "ascend"
    one_line_error(
        ipd("sim", "ascend", "--rise", "nan", "--run", "11", "--steps", "3", "--heading", "0", "--json"),
        "--rise",
    )


def test_jaus_codec_help_is_plain_text():
    done = subprocess.run([sys.executable, "-m", "jaus_codec", "--help"], capture_output=True, text=True)
    assert done.returncode == 0
    assert "``" not in done.stdout and "issue" not in done.stdout.lower()


# ------------------------------------------------------------------------------- one output-path rule
def test_output_paths_follow_one_rule(tmp_path):
    trace = tmp_path / "t.jsonl"
    assert ipd(*SIM, "--max-time", "2", "--record", str(trace)).returncode in (0, 1)
    (tmp_path / "adir").mkdir()
    cases = [
        (["plot", str(trace), "-o", str(tmp_path / "x")], "no suffix"),
        (["plot", str(trace), "-o", str(tmp_path / "adir")], "no suffix"),
        (["plot", str(trace), "-o", "/dev/full"], "no suffix"),
        (["plot", str(trace), "-o", str(tmp_path / "x.jpg")], "unknown suffix .jpg"),
        (["dot", "--trace", str(trace), "-o", str(tmp_path / "x.pdf")], "unknown suffix .pdf"),
        (["dot", "--trace", str(trace), "-o", str(tmp_path / "no" / "x.dot")], "does not exist"),
        (["run", "--record", str(tmp_path / "nonexist" / "dir" / "x.jsonl")], "does not exist"),
        ([*SIM, "--record", str(tmp_path / "nonexist" / "x.jsonl")], "does not exist"),
        (["campaign", "--runs", "1", "--seed", "0", "--out", str(tmp_path / "a" / "b")], "does not exist"),
    ]
    for argv, names in cases:
        one_line_error(ipd(*argv), names)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "t.jsonl"]  # nothing created on the way
    # The file is written exactly where named, in the format asked for.
    assert ipd("plot", str(trace), "-o", str(tmp_path / "p.svg")).returncode == 0
    assert (tmp_path / "p.svg").read_text().lstrip().startswith("<?xml")
    assert ipd("plot", str(trace), "-o", str(tmp_path / "plain"), "--format", "png").returncode == 0
    assert (tmp_path / "plain").read_bytes()[:4] == b"\x89PNG" and not (tmp_path / "plain.png").exists()
    assert ipd("dot", "--trace", str(trace), "-o", str(tmp_path / "t.dot")).returncode == 0
    assert (tmp_path / "t.dot").read_text().startswith("digraph")
    full = ipd("plot", str(trace), "-o", "/dev/full", "--format", "png")
    one_line_error(full, "/dev/full")


def test_heading_panel_unwraps_0_and_360():
    headings = [359.0, 359.5, 0.2, 0.8, 359.9, 1.0]
    drawn = unwrap_deg(headings, [0.0] * len(headings))
    assert max(drawn) - min(drawn) < 3.0  # small swings about the stair heading, not a 0-360 band
    assert [round(d, 1) for d in drawn] == [-1.0, -0.5, 0.2, 0.8, -0.1, 1.0]
    free = unwrap_deg([350.0, 355.0, 2.0, 8.0], [math.nan] * 4)  # no stair heading: continuous
    assert [round(d, 1) for d in free] == [350.0, 355.0, 362.0, 368.0]


# --------------------------------------------------------------------------- properties: every parser
# Each verb with the options that take a number (or a spec holding numbers), after a valid prefix.
SLOTS: dict[str, tuple[list[str], ...]] = {
    "run": (
        ["run"],
        ["--seed", "--speed", "--trace-max-bytes", "--stairs", "--dropout", "--max-ticks", "--bind"],
    ),
    "sim": (
        SIM,
        [
            "--rise",
            "--run",
            "--steps",
            "--heading",
            "--seed",
            "--slip",
            "--start-heading",
            "--start-offset",
            "--max-time",
        ],
    ),
    "sim-devices": (
        ["sim-devices"],
        ["--rise", "--run", "--steps", "--heading", "--start-heading", "--start-offset", "--seed"],
    ),
    "replay": (["replay", "x.jsonl"], ["--until", "--stairs"]),
    "dot": (["dot", "--behavior", "ascend"], ["--tick", "--at", "--stairs"]),
    "plot": (["plot", "x.jsonl", "-o", "x.png"], ["--from", "--until", "--dpi"]),
    "campaign": (
        ["campaign", "--runs", "1", "--seed", "0"],
        ["--runs", "--seed", "--workers", "--slip-rate", "--connect-timeout"],
    ),
    "ocu": (["ocu"], ["--authority", "--timeout", "--stairs", "--poll"]),
    "send": (["send"], ["--authority", "--timeout"], ["query-status"]),
    "send wrench": (["send", "wrench"], ["--linear", "--turn", "--hold"]),
    "send set-aux": (["send", "set-aux"], ["--front-deg", "--rear-deg"]),
    "send set-behavior": (
        ["send", "set-behavior", "1", "--rise", "7", "--run", "11", "--steps", "3", "--heading", "0"],
        ["--rise", "--run", "--steps", "--heading"],
    ),
    "send query-status": (["send", "query-status"], ["--component"]),
    "send subscribe": (["send", "subscribe", "status", "--rate", "1"], ["--rate", "--count", "--duration"]),
}
NASTY = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e999",
    "-1",
    "-0",
    "0",
    "0x10",
    "1_0",
    "99999999999",
    "",
    " ",
    "7,11,12,nan",
    "7,11,12",
    "ir@nan+1",
    "yaw@1:1e400",
    "\x00",
    "١٢",
]
VALUES = st.one_of(
    st.sampled_from(NASTY),
    st.text(max_size=24),
    st.floats().map(repr),
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.lists(st.floats(allow_nan=True).map(repr), min_size=1, max_size=5).map(",".join),
)


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    if hasattr(value, "__dataclass_fields__"):
        return all(_finite(getattr(value, f)) for f in value.__dataclass_fields__)
    return True


def _parse(argv: list[str]) -> tuple[Any, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            return ipd_cli.parse(argv), err.getvalue()
        except SystemExit as exc:
            assert exc.code == 2, (argv, exc.code)
            return None, err.getvalue()


@pytest.mark.parametrize("verb", sorted(SLOTS))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_every_parser_refuses_bad_numbers_in_one_line_or_gives_finite_values(verb, data):
    prefix, options, *suffix = SLOTS[verb]
    option = data.draw(st.sampled_from(options))
    value = data.draw(VALUES)
    args, err = _parse([*prefix, f"{option}={value}", *(suffix[0] if suffix else [])])
    if args is None:
        assert err.count("\n") == 1 and err.startswith("ipd"), err
        assert "Traceback" not in err
    else:
        assert all(_finite(v) for v in vars(args).values()), vars(args)


@settings(max_examples=40, deadline=None)
@given(
    rise=st.floats(),
    run=st.floats(),
    steps=st.integers(min_value=-5, max_value=400),
    heading=st.floats(),
    start=st.one_of(st.none(), st.floats()),
)
def test_sim_json_is_always_valid_json_or_one_line(rise, run, steps, heading, start):
    argv = [
        "sim",
        "ascend",
        f"--rise={rise!r}",
        f"--run={run!r}",
        f"--steps={steps}",
        f"--heading={heading!r}",
    ]
    argv += ["--max-time=0.5", "--json", *([f"--start-heading={start!r}"] if start is not None else [])]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = ipd_cli.main(argv)
    if code == 2:
        assert err.getvalue().count("\n") == 1 and not out.getvalue()
    else:
        assert code in (0, 1)
        assert strict_json(out.getvalue())["steps"] == steps


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    body=st.lists(
        st.lists(
            st.one_of(st.sampled_from(NASTY), st.floats().map(repr), st.text(max_size=6)),
            min_size=3,
            max_size=3,
        ),
        max_size=6,
    )
)
def test_stairs_on_any_csv_is_json_or_one_line(tmp_path, body):
    path = tmp_path / "ir.csv"
    path.write_text(
        "t,front_adc,rear_adc\n" + "".join(",".join(row) + "\n" for row in body), errors="replace"
    )
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = ipd_cli.main(["stairs", str(path), "--json"])
    if code == 2:
        assert err.getvalue().count("\n") == 1
        assert "row" in err.getvalue() or "no data rows" in err.getvalue()
    else:
        assert code == 0 and "count" in strict_json(out.getvalue().splitlines()[-1])


@settings(max_examples=60, deadline=None)
@given(hexes=st.lists(st.binary(min_size=1, max_size=40).map(bytes.hex), min_size=1, max_size=4))
def test_jaus_codec_decode_prints_only_json(hexes):
    from jaus_codec.__main__ import main as codec_main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = codec_main(["decode", *hexes])
    assert code in (0, 2)
    assert len(out.getvalue().splitlines()) == len(hexes)
    for line in out.getvalue().splitlines():
        strict_json(line)


def test_kinds_reject_what_they_should():
    for parse, bad in (
        (kinds.seed, ["-1", "1.5", "nan", str(2**64)]),
        (kinds.duration_s, ["0", "-1", "nan", "inf"]),
        (kinds.port, ["-1", "65536", "x"]),
        (kinds.stairs, ["7,11,12", "7,11,0,0", "0,11,3,0", "7,11,3,inf", "25,11,3,0"]),
    ):
        for text in bad:
            with pytest.raises(kinds.ArgError):
                parse(text)
    assert kinds.stairs("7,11,12,-90").heading_deg == 270.0
    assert kinds.seed("0") == 0 and kinds.port("0") == 0


def test_the_output_rule_is_one_function(tmp_path):
    assert kinds.output_file(str(tmp_path / "a.PNG"), ("png", "svg")) == (Path(tmp_path / "a.PNG"), "png")
    with pytest.raises(ipd_cli.UsageError, match="no suffix"):
        kinds.output_file(str(tmp_path / "a"), ("png",))
