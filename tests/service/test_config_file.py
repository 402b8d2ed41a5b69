"""The config file of a real robot: TOML, validated, one-line errors."""

from __future__ import annotations

import pytest

from ipd.core.profile import ANDROS
from ipd.service.config import ConfigError, load_config, parse_host_port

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
