"""The Foxglove layout shipped as docs/foxglove/colcos.json ("Import from file…" in Foxglove or
Lichtblick): the 3D scene and the screen beside one robot's plots and the arena's status.

The layout's JSON is the app's own (``configById`` and a mosaic ``layout`` tree of split
percentages); ``colcos-foxglove --layout FILE`` writes it for another robot.
"""

from __future__ import annotations

import json
import math
from typing import Any

from colcos_interfaces_py import names
from colcos_interfaces_py.spec import DEFAULT_SPEC

SCENE_3D = "3D!colcos"
SCREEN = "Image!colcos"
COMMANDS = "Plot!colcos-wheels"
PROXIMITY = "Plot!colcos-proximity"
STATUS = "DiagnosticStatusPanel!colcos"


def _series(value: str, label: str) -> dict[str, Any]:
    return {"value": value, "enabled": True, "timestampMethod": "headerStamp", "label": label}


def layout(robot: str = "robot_1") -> dict[str, Any]:
    """The layout, its plots of ``robot``."""
    wheel = names.robot_topic(robot, names.WHEEL_CMD)
    proximity = names.robot_topic(robot, names.PROXIMITY)
    return {
        "configById": {
            SCENE_3D: {
                "followTf": names.ARENA_FRAME,
                "scene": {"transforms": {"showLabel": False}},
                "topics": {names.SCENE_CHANNEL: {"visible": True},
                           names.TF_CHANNEL: {"visible": True}},
                "cameraState": {"perspective": False, "distance": 2.0, "phi": 0.0,
                                "thetaOffset": 0.0, "targetOffset": [0.715, 0.4, 0.0],
                                "target": [0.0, 0.0, 0.0], "fovy": 45, "near": 0.01,
                                "far": 100},
            },
            SCREEN: {"imageMode": {"imageTopic": names.SCREEN_JPEG_CHANNEL}},
            COMMANDS: {"title": f"{robot} wheel commands (rad/s)", "paths": [
                _series(f"{wheel}.velocity[{k}]", joint)
                for k, joint in enumerate(names.WHEEL_JOINTS)],
                "showLegend": True, "xAxisVal": "timestamp"},
            PROXIMITY: {"title": f"{robot} front proximity (m)", "paths": [
                _series(f"{proximity}.ranges[{k}]", f"{math.degrees(angle):+.0f} deg")
                for k, angle in enumerate(DEFAULT_SPEC.proximity_angles_rad)],
                "showLegend": True, "xAxisVal": "timestamp"},
            STATUS: {"topicToRender": names.ARENA_STATUS, "selectedHardwareId": "sim",
                     "selectedName": "colcos arena"},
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
