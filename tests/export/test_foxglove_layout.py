"""docs/foxglove_layout.json: built from the channel definitions, every panel names a field a channel
has, and the README's picture of it is drawn from an exported MCAP file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from foxglove_helpers import ipd, record_climb

from ipd.observe.foxglove_channels import BY_TOPIC
from ipd.observe.foxglove_layout import layout, layout_json, panel_paths

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_layout_is_the_one_the_code_builds() -> None:
    assert (ROOT / "docs/foxglove_layout.json").read_text() == layout_json()


def test_every_panel_names_a_field_of_its_channel() -> None:
    config = layout()["configById"]
    named = [p["value"] for panel in config.values() for p in panel.get("paths", ())]
    assert len(named) == len(panel_paths()) >= 10
    for value in named:
        topic, _, name = value.rpartition(".")
        assert name in BY_TOPIC[topic].schema["properties"], value
    assert set(config["3D!scene"]["topics"]) == {"/ipd/scene/stairs", "/ipd/scene/robot"}
    assert config["RosOut!log"]["topicToRender"] in BY_TOPIC
    assert config["RawMessages!tree"]["topicPath"].rpartition(".")[0] in BY_TOPIC


def test_every_panel_is_placed_once_in_the_mosaic() -> None:
    placed: list[str] = []

    def walk(node: object) -> None:
        if isinstance(node, str):
            placed.append(node)
        else:
            assert isinstance(node, dict)
            walk(node["first"])
            walk(node["second"])

    walk(layout()["layout"])
    assert sorted(placed) == sorted(layout()["configById"])


def test_the_picture_is_drawn_from_the_mcap(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    trace = record_climb(tmp_path / "short.jsonl", "--max-time", "8")
    mcap = tmp_path / "short.mcap"
    assert ipd("export", str(trace), "-o", str(mcap)).returncode == 0
    from ipd.observe.foxglove_layout import render

    png = tmp_path / "layout.png"
    render(str(mcap), str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((ROOT / "docs/foxglove_layout.json").read_text())["layout"]["direction"] == "row"
