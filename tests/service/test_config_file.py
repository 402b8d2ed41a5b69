"""The config file of a real robot: TOML, validated, one-line errors."""

from __future__ import annotations

import pytest

from ipd.core.profile import ANDROS
from ipd.service.config import ConfigError, load_config
from ipd.service.hostport import parse_host_port

GOOD = """
profile = "andros"
[serial]
compass = "/dev/ttyUSB0"
sensor_board = "/dev/ttyUSB1"
andros = "/dev/ttyUSB2"
[jaus]
bind = "0.0.0.0:3794"
subsystem = 3
[trace]
path = "/tmp/x.jsonl"
"""


def test_good_config(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(GOOD)
    config = load_config(path)
    assert config.profile is ANDROS
    assert config.serial is not None and config.serial.andros == "/dev/ttyUSB2"
    assert config.bind == "0.0.0.0:3794" and config.subsystem == 3 and config.node == 1
    assert config.trace_path == "/tmp/x.jsonl"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("profile = 'tank'", "unknown profile"),
        ("colour = 1", "unknown key colour"),
        ("[serial]\ncompass = '/dev/a'", "serial.andros is missing"),
        ("[jaus]\nsubsystem = 300", "jaus.subsystem"),
        ("[jaus]\nbind = 'nowhere'", "jaus.bind"),
        ("[jaus]\nport = 1", "unknown key jaus.port"),
        ("this is = not toml =", "not valid TOML"),
    ],
)
def test_bad_config_is_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="No such file"):
        load_config(tmp_path / "none.toml")


def test_host_port():
    assert parse_host_port("127.0.0.1:0") == ("127.0.0.1", 0)
    for bad in ("127.0.0.1", ":80", "h:x", "h:70000"):
        with pytest.raises(ValueError):
            parse_host_port(bad)


def test_discovery_keys(tmp_path):
    path = tmp_path / "robot.toml"
    text = GOOD.replace(
        "subsystem = 3\n",
        'subsystem = 3\nsubsystem_name = "Andros F6A"\nnode_name = "front"\n'
        'peers = ["10.0.0.2:3794", "judp://10.0.0.3:3794"]\nallow = ["10.0.0.0/24", 2]\n'
        '[jaus.component_names]\nipd = "stair climber"\n',
    )
    path.write_text(text)
    config = load_config(path)
    assert (config.identity.subsystem, config.identity.node, config.identity.component(99)) == (
        "Andros F6A",
        "front",
        "stair climber",
    )
    assert config.identity.component(33) == "Primitive Driver"
    assert [(p.host, p.port, p.framing) for p in config.peers] == [
        ("10.0.0.2", 3794, None),
        ("10.0.0.3", 3794, "judp"),
    ]
    assert config.allow is not None and config.allow.to_json() == ["10.0.0.0/24", 2]
    assert (
        load_config_text(tmp_path, GOOD).allow is None
    )  # no list: anyone may command (a warning off loopback)


def load_config_text(tmp_path, text):
    path = tmp_path / "other.toml"
    path.write_text(text)
    return load_config(path)


@pytest.mark.parametrize(
    ("jaus", "message"),
    [
        ('peers = ["nowhere"]', "jaus.peers"),
        ('peers = "10.0.0.2:3794"', "jaus.peers"),
        ('allow = ["not a network"]', "jaus.allow"),
        ("allow = [999]", "jaus.allow"),
        ('subsystem_name = ""', "jaus.subsystem_name"),
        ("node_name = '" + "x" * 80 + "'", "jaus.node_name"),
        ("[jaus.component_names]\nwheel = 'x'", "jaus.component_names.wheel"),
    ],
)
def test_bad_discovery_keys_are_one_line(tmp_path, jaus, message):
    with pytest.raises(ConfigError, match=message) as err:
        load_config_text(tmp_path, GOOD.replace("subsystem = 3\n", f"subsystem = 3\n{jaus}\n"))
    assert "\n" not in str(err.value)
