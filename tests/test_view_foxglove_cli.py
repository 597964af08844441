"""colcos-foxglove's command line and its shipped layout (docs/foxglove/colcos.json)."""

from __future__ import annotations

import json
import subprocess

import pytest

from colcos_interfaces_py import names
from colcos_view.layout import layout, layout_json
from support import BIN, ROOT

SHIPPED = ROOT / "docs" / "foxglove" / "colcos.json"


def _leaves(tree: object) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    assert isinstance(tree, dict) and tree["direction"] in ("row", "column"), tree
    assert 0 < tree["splitPercentage"] < 100
    return _leaves(tree["first"]) + _leaves(tree["second"])


def _topics(value: object) -> set[str]:
    """Every topic a panel names (the part of a message path before the first '.')."""
    if isinstance(value, dict):
        return set().union(*(_topics(v) | ({k} if k.startswith("/") else set())
                             for k, v in value.items()))
    if isinstance(value, list):
        return set().union(set(), *(_topics(v) for v in value))
    if isinstance(value, str) and value.startswith("/"):
        return {value.split(".")[0]}
    return set()


def test_the_shipped_layout_is_the_generated_one() -> None:
    assert SHIPPED.read_text(encoding="utf-8") == layout_json()


def test_every_panel_is_placed_once_and_names_only_colcos_topics() -> None:
    shipped = layout()
    assert sorted(_leaves(shipped["layout"])) == sorted(shipped["configById"])
    assert _topics(shipped["configById"]) == {
        names.SCENE_CHANNEL, names.TF_CHANNEL, names.SCREEN_JPEG_CHANNEL, names.ARENA_STATUS,
        "/robot_1/wheel_cmd", "/robot_1/proximity"}
    assert _topics(layout("robot_7")["configById"]) >= {"/robot_7/wheel_cmd",
                                                        "/robot_7/proximity"}


def test_colcos_foxglove_writes_the_layout_for_a_robot(tmp_path) -> None:
    out = tmp_path / "layout.json"
    done = subprocess.run([str(BIN / "colcos-foxglove"), "--layout", str(out),
                           "--layout-robot", "robot_3"], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text()) == layout("robot_3")
    bad = subprocess.run([str(BIN / "colcos-foxglove"), "--layout", str(out),
                          "--layout-robot", "bob"], capture_output=True, text=True, timeout=60)
    assert (bad.returncode, bad.stderr) == (
        2, "colcos-foxglove: robot name 'bob' is not of the form robot_<n> with n >= 1\n")


def test_a_bad_world_file_is_refused_naming_the_key(tmp_path) -> None:
    bad = tmp_path / "world.yaml"
    bad.write_text("robots: {cont: 2}\n")
    done = subprocess.run([str(BIN / "colcos-foxglove"), "--world", str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith(f"colcos-foxglove: --world {bad}: ")
    assert "cont" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("args, message", [
    (["--port", "x"], "argument --port: 'x': expected a TCP port 0-65535 (0: any free port)"),
    (["--port", "70000"], "argument --port: '70000': expected a TCP port 0-65535"),
    (["--backlog", "0"], "argument --backlog: '0': expected an integer > 0"),
    (["--scene-rate", "nan"], "argument --scene-rate: 'nan': expected a rate > 0 (per second)"),
    (["--jpeg-width", "-4"], "argument --jpeg-width: '-4': expected a width > 0 (pixels)"),
    (["--time", "clock"], "argument --time: invalid choice: 'clock' (choose from 'auto', "
     "'sim', 'wall')"),
    (["--world", "/nonexistent/world.yaml"],
     "colcos-foxglove: --world /nonexistent/world.yaml: no such file (expected a world YAML, "
     "e.g. RUN_DIR/world.yaml)"),
])
def test_bad_flags_are_refused_by_value(args: list[str], message: str) -> None:
    done = subprocess.run([str(BIN / "colcos-foxglove"), *args], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert message in done.stderr


def test_every_panel_has_a_title_and_the_3d_view_shows_no_transform_lines() -> None:
    panels = layout("robot_2")["configById"]
    titles = {
        "3D!colcos": "Arena", "Image!colcos": "Screen",
        "Plot!colcos-wheels": "robot_2 wheel commands (rad/s)",
        "Plot!colcos-proximity": "robot_2 front proximity (m; nothing in range: no point)",
        "DiagnosticStatusPanel!colcos": "Arena status"}
    for key in ("foxglovePanelTitle", "lichtblickPanelTitle"):  # Foxglove's, Lichtblick's
        assert {k: v[key] for k, v in panels.items()} == titles
    view = panels["3D!colcos"]
    assert view["topics"] == {names.SCENE_CHANNEL: {"visible": True},
                              names.TF_CHANNEL: {"visible": False}}
    assert view["transforms"] == {"frame:arena": {"visible": False}}
    assert view["scene"] == {"transforms": {"showLabel": False, "axisScale": 0.001}}
    camera = view["cameraState"]
    # Above the default arena's centre: the offset from the arena frame's origin, a corner.
    assert (camera["target"], camera["targetOffset"], camera["distance"], camera["phi"]) == (
        [0.0, 0.0, 0.0], [0.715, 0.4, 0.0], 1.1, 0.0)


def test_the_proximity_plot_shows_every_beam_and_the_range_they_fall_below() -> None:
    plot = layout("robot_2")["configById"]["Plot!colcos-proximity"]
    assert [(p["value"], p["label"]) for p in plot["paths"]] == [
        ("/robot_2/proximity.ranges[0]", "-40 deg"), ("/robot_2/proximity.ranges[1]", "+0 deg"),
        ("/robot_2/proximity.ranges[2]", "+40 deg"), ("/robot_2/proximity.range_max", "range")]
    assert (plot["minYValue"], plot["maxYValue"]) == (0.0, 0.06)  # range 0.05 m
