"""A viewer node's live scene: it subscribes to the topics the scene model draws from
(tracked poses, wheel commands, ``/arena/status``, the screen) while some view wants it,
and keeps a :class:`~colcos_view.scene.LiveScene` up to date; on request it also
keeps each robot's wheel commands and colour-sensor readings as time series."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.subscription import Subscription
from sensor_msgs.msg import Image, JointState

from colcos_arena import placement
from colcos_interfaces_py import codec, names, world
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.spec import SENSOR_COUNT
from colcos_runtime import qos as rosqos
from colcos_view.scene import LiveScene

DEPTH = 10
SCENE_LEAVES = (names.TRACKED_POSE, names.WHEEL_CMD, names.COLOUR_SENSORS)  # of each robot


@dataclass(frozen=True)
class RobotSeries:
    """One robot's wheel commands and colour-sensor readings taken since the last
    :meth:`SceneFeed.take_series`, in the order they came."""

    command_ns: np.ndarray  # [C] stamps (int64 ns)
    commands: np.ndarray  # [C, 2] left, right (rad/s)
    reading_ns: np.ndarray  # [R] stamps (int64 ns)
    counts: np.ndarray  # [R, 4, 4] raw R, G, B, clear counts of the four sensors (uint16)


def live_scene(world_file: Path | None) -> LiveScene:
    """The live scene of the world in ``world_file`` (the run directory's world.yaml; its
    goals are drawn), or of an unknown world (the default arena, no goals)."""
    if world_file is None:
        return LiveScene(world.ArenaConfig(), np.zeros((0, 2)))
    config = world.load(world_file)
    return LiveScene(config.arena, placement.goal_positions(config),
                     repellent=config.repellent.enabled)


class SceneFeed:
    """The scene's subscriptions of ``node``; ``changed`` is set by every message taken
    for the scene. With ``series``, each robot's wheel commands (and the readings of the
    colour sensors followed) are kept until :meth:`take_series`."""

    def __init__(self, node: Node, scene: LiveScene,
                 on_image: Callable[[np.ndarray, int], None] | None = None, *,
                 series: bool = False) -> None:
        self.node = node
        self.scene = scene
        self.on_image = on_image
        self.series = series
        self.commands: dict[str, list[tuple[int, float, float]]] = {}
        self.readings: dict[str, list[tuple[int, np.ndarray]]] = {}
        self.subs: dict[str, Subscription] = {}
        self.changed = False
        self.stamp_ns = 0  # the latest stamp taken (sim time in lockstep)
        self.images = 0  # screen images taken
        self.rejected = 0

    def follow(self, topics: Iterable[str], *, scene: bool, image: bool,
               sensors: bool = False, commands: bool = True) -> None:
        """Subscribe to those of the shown ``topics`` the scene needs (``scene``), to the
        screen (``image``) and to the robots' colour sensors (``sensors``); drop the
        others. Without ``commands`` the robots' wheel commands are not followed (half the
        messages; the scene then shows ``stopped`` only for robots the arena counts done).
        With ``series``, a robot's wheel commands are followed from when its tracked pose
        is shown, before its robot publishes any: its series start with its first
        command."""
        wanted: dict[str, tuple[type, Callable[..., None]]] = {}
        for topic in topics:
            split = names.split_robot_topic(topic)
            robot, leaf = split if split is not None and split[1] in SCENE_LEAVES else ("", "")
            if leaf == names.COLOUR_SENSORS:
                if sensors:
                    wanted[topic] = (Image, self._reading(robot))
            elif scene and leaf:
                if leaf == names.TRACKED_POSE:
                    wanted[topic] = (PoseStamped, self._pose(robot))
                    if self.series:
                        wanted[names.robot_topic(robot, names.WHEEL_CMD)] = (
                            JointState, self._command(robot))
                elif commands or self.series:
                    wanted[topic] = (JointState, self._command(robot))
            elif scene and topic == names.ARENA_STATUS:
                wanted[topic] = (DiagnosticArray, self._status)
            elif image and topic == names.PHEROMONE_IMAGE:
                wanted[topic] = (Image, self._image)
        for topic in [t for t in self.subs if t not in wanted]:
            self.node.destroy_subscription(self.subs.pop(topic))
        for topic, (cls, callback) in wanted.items():
            if topic not in self.subs:
                offers = [i.qos_profile for i in self.node.get_publishers_info_by_topic(topic)]
                self.subs[topic] = self.node.create_subscription(
                    cls, topic, callback, rosqos.following(offers, DEPTH))

    def _take(self, stamp_ns: int) -> None:
        self.stamp_ns = max(self.stamp_ns, stamp_ns)
        self.changed = True

    def _pose(self, robot: str) -> Callable[[PoseStamped], None]:
        def on_pose(msg: PoseStamped) -> None:
            stamp = codec.stamp_ns(msg.header.stamp)
            self.scene.pose(robot, stamp / 1e9, codec.decode_pose(msg))
            self._take(stamp)
        return on_pose

    def _command(self, robot: str) -> Callable[[JointState], None]:
        def on_command(msg: JointState) -> None:
            try:
                stamp, left, right = codec.decode_wheel_cmd(msg)
            except MessageFormatError:
                self.rejected += 1
                return
            self.scene.command(robot, left, right)
            self.changed = True
            if self.series:
                self.commands.setdefault(robot, []).append((stamp, left, right))
        return on_command

    def _reading(self, robot: str) -> Callable[[Image], None]:
        def on_reading(msg: Image) -> None:
            try:
                counts = codec.decode_colour_sensors(msg)
            except MessageFormatError:
                self.rejected += 1
                return
            if self.series:
                self.readings.setdefault(robot, []).append(
                    (codec.stamp_ns(msg.header.stamp), counts))
        return on_reading

    def take_series(self) -> dict[str, RobotSeries]:
        """Per robot, the commands and readings kept since the last call (then forgotten)."""
        commands, self.commands = self.commands, {}
        readings, self.readings = self.readings, {}
        out = {}
        for robot in sorted(set(commands) | set(readings)):
            cmds = commands.get(robot, [])
            reads = readings.get(robot, [])
            out[robot] = RobotSeries(
                np.array([c[0] for c in cmds], dtype=np.int64),
                np.array([c[1:] for c in cmds], dtype=np.float64).reshape(-1, 2),
                np.array([r[0] for r in reads], dtype=np.int64),
                np.array([r[1] for r in reads], dtype=np.uint16).reshape(
                    -1, SENSOR_COUNT, 4))
        return out

    def _status(self, msg: DiagnosticArray) -> None:
        if msg.status:
            self.scene.set_status(codec.decode_status(msg))
            self.changed = True

    def _image(self, msg: Image) -> None:
        try:
            pixels = codec.decode_rgb_image(msg)
        except MessageFormatError:
            self.rejected += 1
            return
        stamp = codec.stamp_ns(msg.header.stamp)
        self.scene.set_image(pixels)
        self.images += 1
        self._take(stamp)
        if self.on_image is not None:
            self.on_image(pixels, stamp)
