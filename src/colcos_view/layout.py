"""The Foxglove layout shipped as docs/foxglove/colcos.json ("Import from file…" in Foxglove or
Lichtblick): the 3D scene and the screen beside one robot's plots and the arena's status.

The layout's JSON is the app's own (``configById`` and a mosaic ``layout`` tree of split
percentages); ``colcos-foxglove --layout FILE`` writes it for another robot. Each panel's title
is in its config under both apps' keys (Foxglove reads ``foxglovePanelTitle``, Lichtblick
``lichtblickPanelTitle``). The 3D view looks down on the default arena's centre (the camera's
``targetOffset`` from the ``arena`` frame's origin, a corner; ``target`` is a field both apps
ignore); it shows the scene alone (drawn in the ``arena`` frame, it needs no transform):
``/colcos/tf`` unticked, the root frame hidden, and every frame's axes drawn at a thousandth of
their size, since the app draws the axes of each frame it hears of (the robots' base_link,
whatever their number) until each is hidden by name. A proximity beam reads +inf when nothing
is within range, which a plot leaves out, so beside the beams the plot shows the sensor's range
(``range_max``) as the line they fall below when something comes near.
"""

from __future__ import annotations

import json
import math
from typing import Any

from colcos_interfaces_py import names
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import ArenaConfig

SCENE_3D = "3D!colcos"
SCREEN = "Image!colcos"
COMMANDS = "Plot!colcos-wheels"
PROXIMITY = "Plot!colcos-proximity"
STATUS = "DiagnosticStatusPanel!colcos"
# The camera's distance above the arena's centre: the default arena (1.43 x 0.8 m) fills the
# 3D panel (fovy 45 degrees: 0.83 x the distance in view vertically).
CAMERA_DISTANCE_M = 1.1
AXIS_SCALE = 0.001  # the frames' axes, too small to see (the app draws one per frame)
TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")


def _titled(title: str, config: dict[str, Any]) -> dict[str, Any]:
    """A panel's ``config`` with its ``title`` under both apps' keys."""
    return {**{key: title for key in TITLE_KEYS}, **config}


def _series(value: str, label: str) -> dict[str, Any]:
    return {"value": value, "enabled": True, "timestampMethod": "headerStamp", "label": label}


def layout(robot: str = "robot_1") -> dict[str, Any]:
    """The layout, its plots of ``robot``."""
    wheel = names.robot_topic(robot, names.WHEEL_CMD)
    proximity = names.robot_topic(robot, names.PROXIMITY)
    arena = ArenaConfig()
    reach = DEFAULT_SPEC.proximity_range_m
    return {
        "configById": {
            SCENE_3D: _titled("Arena", {
                "followTf": names.ARENA_FRAME,
                "scene": {"transforms": {"showLabel": False, "axisScale": AXIS_SCALE}},
                "transforms": {f"frame:{names.ARENA_FRAME}": {"visible": False}},
                "topics": {names.SCENE_CHANNEL: {"visible": True},
                           names.TF_CHANNEL: {"visible": False}},
                "cameraState": {"perspective": False, "distance": CAMERA_DISTANCE_M,
                                "phi": 0.0, "thetaOffset": 0.0, "target": [0.0, 0.0, 0.0],
                                "targetOffset": [arena.width_m / 2, arena.height_m / 2, 0.0],
                                "targetOrientation": [0.0, 0.0, 0.0, 1.0], "fovy": 45,
                                "near": 0.01, "far": 100},
            }),
            SCREEN: _titled("Screen", {"imageMode": {"imageTopic": names.SCREEN_JPEG_CHANNEL}}),
            COMMANDS: _titled(f"{robot} wheel commands (rad/s)", {"paths": [
                _series(f"{wheel}.velocity[{k}]", joint)
                for k, joint in enumerate(names.WHEEL_JOINTS)],
                "showLegend": True, "xAxisVal": "timestamp"}),
            PROXIMITY: _titled(f"{robot} front proximity (m; nothing in range: no point)", {
                "paths": [_series(f"{proximity}.ranges[{k}]", f"{math.degrees(angle):+.0f} deg")
                          for k, angle in enumerate(DEFAULT_SPEC.proximity_angles_rad)]
                + [_series(f"{proximity}.range_max", "range")],
                "minYValue": 0.0, "maxYValue": round(reach * 1.2, 6),
                "showLegend": True, "xAxisVal": "timestamp"}),
            STATUS: _titled("Arena status", {
                "topicToRender": names.ARENA_STATUS, "selectedHardwareId": "sim",
                "selectedName": "colcos arena"}),
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row", "splitPercentage": 60,
            "first": {"direction": "column", "splitPercentage": 65, "first": SCENE_3D,
                      "second": SCREEN},
            "second": {"direction": "column", "splitPercentage": 66,
                       "first": {"direction": "column", "splitPercentage": 50,
                                 "first": COMMANDS, "second": PROXIMITY},
                       "second": STATUS},
        },
    }


def layout_json(robot: str = "robot_1") -> str:
    return json.dumps(layout(robot), indent=2) + "\n"
