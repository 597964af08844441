"""The scene model as Foxglove messages: a ``SceneUpdate`` for the 3D panel, the robots'
frame transforms and a downscaled JPEG of the screen (plain functions, no ROS).

Everything lies in the ``arena`` frame (metres, z up, the screen at z = 0): the arena's
outline, each goal as a flat disc (blue while free, green once held), each robot as a
short cylinder coloured by its state with its heading as an arrow, its four colour sensors
as dots, its trail and its name.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CompressedImage,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from colcos_interfaces_py import names
from colcos_view.scene import FREE_GOAL_RGB, HELD_GOAL_RGB, STATE_RGB, Scene

ROBOT_HEIGHT_M = 0.02
SENSOR_DOT_M = 0.004
JPEG_QUALITY = 80
_NS = 1_000_000_000


def timestamp(stamp_ns: int) -> Timestamp:
    return Timestamp(stamp_ns // _NS, stamp_ns % _NS)


def _colour(rgb: tuple[int, int, int], alpha: float = 1.0) -> Color:
    return Color(r=rgb[0] / 255, g=rgb[1] / 255, b=rgb[2] / 255, a=alpha)


def _pose(x: float, y: float, z: float = 0.0, heading: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z),
                orientation=Quaternion(z=math.sin(heading / 2), w=math.cos(heading / 2)))


def _text(x: float, y: float, text: str, rgb: tuple[int, int, int]) -> TextPrimitive:
    return TextPrimitive(pose=_pose(x, y, 0.03), billboard=True, font_size=14.0,
                         scale_invariant=True, color=_colour(rgb), text=text)


def scene_update(scene: Scene, stamp_ns: int) -> SceneUpdate:
    """The 3D panel's entities for ``scene`` (ids ``arena``, ``goal_K``, ``robot_i``)."""
    stamp = timestamp(stamp_ns)
    frame = names.ARENA_FRAME
    w, h = scene.arena.width_m, scene.arena.height_m
    outline = LinePrimitive(type=LinePrimitiveLineType.LineLoop, thickness=0.004,
                            points=[Point3(x=x, y=y) for x, y in ((0, 0), (w, 0), (w, h),
                                                                   (0, h))],
                            color=_colour((200, 200, 200)))
    entities = [SceneEntity(timestamp=stamp, frame_id=frame, id="arena", lines=[outline])]
    disc = 2 * (scene.robot_radius_m + 0.005)
    for k, goal in enumerate(scene.goals):
        rgb = HELD_GOAL_RGB if goal.occupant else FREE_GOAL_RGB
        x, y = (float(v) for v in goal.position)
        entities.append(SceneEntity(
            timestamp=stamp, frame_id=frame, id=f"goal_{k}",
            cylinders=[CylinderPrimitive(pose=_pose(x, y, 0.001),
                                         size=Vector3(x=disc, y=disc, z=0.002),
                                         bottom_scale=1.0, top_scale=1.0,
                                         color=_colour(rgb, 0.5))],
            texts=[_text(x, y + disc, f"goal {k}", rgb)]))
    r = scene.robot_radius_m
    for robot in scene.robots:
        rgb = STATE_RGB[robot.state]
        x, y, heading = (float(v) for v in robot.pose)
        trail = [Point3(x=float(px), y=float(py), z=0.001) for px, py in robot.trail]
        entities.append(SceneEntity(
            timestamp=stamp, frame_id=frame, id=robot.name,
            cylinders=[CylinderPrimitive(pose=_pose(x, y, ROBOT_HEIGHT_M / 2, heading),
                                         size=Vector3(x=2 * r, y=2 * r, z=ROBOT_HEIGHT_M),
                                         bottom_scale=1.0, top_scale=1.0,
                                         color=_colour(rgb))],
            arrows=[ArrowPrimitive(pose=_pose(x, y, ROBOT_HEIGHT_M + 0.002, heading),
                                   shaft_length=1.2 * r, shaft_diameter=0.004,
                                   head_length=0.4 * r, head_diameter=0.01,
                                   color=_colour((0, 0, 0)))],
            spheres=[SpherePrimitive(pose=_pose(float(sx), float(sy), 0.003),
                                     size=Vector3(x=SENSOR_DOT_M, y=SENSOR_DOT_M,
                                                  z=SENSOR_DOT_M),
                                     color=_colour((0, 0, 0))) for sx, sy in robot.sensors],
            lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=0.003,
                                 points=trail, color=_colour(rgb, 0.8))] if len(trail) > 1
            else [],
            texts=[_text(x, y - 2.5 * r, f"{robot.name} {robot.state}", rgb)]))
    return SceneUpdate(entities=entities)


def transforms(scene: Scene, stamp_ns: int) -> FrameTransforms:
    """``arena`` → ``robot_i/base_link`` for every robot at its pose."""
    stamp = timestamp(stamp_ns)
    out = []
    for robot in scene.robots:
        x, y, heading = (float(v) for v in robot.pose)
        out.append(FrameTransform(
            timestamp=stamp, parent_frame_id=names.ARENA_FRAME,
            child_frame_id=names.base_link(robot.name), translation=Vector3(x=x, y=y),
            rotation=Quaternion(z=math.sin(heading / 2), w=math.cos(heading / 2))))
    return FrameTransforms(transforms=out)


def jpeg(image: np.ndarray, width_px: int, stamp_ns: int,
         quality: int = JPEG_QUALITY) -> CompressedImage:
    """The screen image (``[H, W, 3]`` RGB) as a JPEG ``width_px`` wide (the aspect kept;
    never enlarged)."""
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"screen image of shape {image.shape}: expected [H, W, 3]")
    h, w = image.shape[:2]
    if width_px < w:
        size = (width_px, max(1, round(h * width_px / w)))
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("OpenCV could not encode the screen image as JPEG")
    return CompressedImage(timestamp=timestamp(stamp_ns), frame_id=names.ARENA_FRAME,
                           data=data.tobytes(), format="jpeg")
