"""``colcos-robot``: one robot's controller as a ROS node (one OS process per robot).

Subscribes to its ``colour_sensors`` and ``proximity`` (paired by stamp) and answers every
reading with exactly one ``wheel_cmd`` carrying that reading's stamp. It sees nothing but
its sensors; when it has stopped on a goal it asks the arena to release repellent.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import cast

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.task import Future
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger

from colcos_interfaces_py import codec, names, release
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.controller_params import ControllerParams
from colcos_interfaces_py.errors import ConfigError, InterfaceError, MessageFormatError
from colcos_interfaces_py.robot_process import RobotRuntime
from colcos_interfaces_py.seeding import robot_rng
from colcos_interfaces_py.settings import replace_path
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_robot import controller
from colcos_robot.controller import Memory
from colcos_robot.readings import ReadingPairer
from colcos_runtime import qos
from colcos_runtime.commands import own_args
from colcos_runtime.parameters import (
    Knob,
    declare_knobs,
    refuse_unknown_parameters,
    reject_changes,
)
from colcos_runtime.rosmain import spin_node

KNOBS = [Knob(f.name, (f.name,)) for f in ControllerParams.__dataclass_fields__.values()]
RUNTIME_KNOBS = [Knob(f.name, (f.name,)) for f in RobotRuntime.__dataclass_fields__.values()]


class RobotNode(Node):
    """The controller of one robot, driven by its sensor readings."""

    def __init__(self, params: ControllerParams, dt: float) -> None:
        super().__init__(names.ROBOT_NODE)
        self.params = params
        for path, value in declare_knobs(self, params, KNOBS).items():
            self.params = replace_path(self.params, path, value, "controller")
        self.spec = DEFAULT_SPEC
        runtime = RobotRuntime()
        for path, value in declare_knobs(self, runtime, RUNTIME_KNOBS).items():
            runtime = replace_path(runtime, path, value, "robot")
        self.runtime = runtime
        refuse_unknown_parameters(self)
        self.dt = dt
        seed, index = runtime.seed, runtime.index
        self.name = self.get_namespace().strip("/")
        if index == 0:
            try:
                index = names.robot_index(self.name)
            except ValueError as err:
                raise ConfigError(f"namespace {self.get_namespace()!r}: {err}; start it with "
                                  "--ros-args -r __ns:=/robot_<n> or -p index:=<n>") from err
        self.index = index
        self.rng = robot_rng(seed, index)
        self.memory = Memory.initial(())
        self.readings: ReadingPairer[Image | LaserScan] = ReadingPairer()
        self.releasing = False
        self.faults: set[str] = set()
        self.cmd_pub = self.create_publisher(JointState, names.WHEEL_CMD, qos.COMMAND_QOS,
                                             event_callbacks=qos.QUIET_PUBLISHER)
        self.release_client = self.create_client(Trigger, names.RELEASE_PHEROMONE)
        self.subs: list[Subscription] = []
        # Subscribe only once the arena can hear us: a reading must never go unanswered.
        self.ready_timer = self.create_timer(0.02, self._check_ready)
        self.last_reading_at = 0.0  # monotonic time of the last reading (0: none yet)
        self.holding = False
        if runtime.hold_after_s > 0:
            self.hold_timer = self.create_timer(min(0.25, runtime.hold_after_s / 4),
                                                self._check_readings)
        self.add_on_set_parameters_callback(reject_changes)
        self.get_logger().info(f"{self.name}: index {index}, seed {seed}, release "
                               f"{self.params.release}; waiting for the arena")

    def _check_ready(self) -> None:
        if self.cmd_pub.get_subscription_count() < 1:
            return
        if self.params.release and not self.release_client.service_is_ready():
            return
        self.ready_timer.cancel()
        self.subs = [
            self.create_subscription(Image, names.COLOUR_SENSORS, self._on_colour,
                                     qos.SENSOR_QOS, event_callbacks=qos.QUIET_SUBSCRIPTION),
            self.create_subscription(LaserScan, names.PROXIMITY, self._on_proximity,
                                     qos.SENSOR_QOS, event_callbacks=qos.QUIET_SUBSCRIPTION),
        ]
        self.get_logger().info(f"{self.name}: arena found; subscribed to its sensors")

    def _on_colour(self, msg: Image) -> None:
        self._pair(codec.stamp_ns(msg.header.stamp), "colour", msg)

    def _on_proximity(self, msg: LaserScan) -> None:
        self._pair(codec.stamp_ns(msg.header.stamp), "proximity", msg)

    def _pair(self, stamp: int, kind: str, msg: Image | LaserScan) -> None:
        jumps = self.readings.clock_jumps
        reading = self.readings.add(stamp, kind, msg)
        if reading is None:
            return
        if self.readings.clock_jumps > jumps:  # logged at most every 5 s, with the count
            self.get_logger().warning(
                f"{self.name}: reading stamps went back to {stamp} ns; following the new "
                f"stamps ({self.readings.clock_jumps} times so far)", throttle_duration_sec=5.0)
        halves = reading[1]  # each kind holds what _on_colour or _on_proximity gave
        self._on_reading(stamp, cast(Image, halves["colour"]),
                         cast(LaserScan, halves["proximity"]))

    def _fault(self, err: MessageFormatError) -> None:
        kind = f"{err.kind} {err.detail.split(' ')[0]}"  # e.g. "colour_sensors encoding"
        if kind not in self.faults:
            self.faults.add(kind)
            self.get_logger().warning(f"{self.name}: bad reading, sending zero: {err}")

    def _check_readings(self) -> None:
        """No reading for hold_after_s (the arena died?): send zero once and hold still."""
        if self.holding or not self.last_reading_at:
            return
        silent = time.monotonic() - self.last_reading_at
        if silent > self.runtime.hold_after_s:
            self.holding = True
            self.get_logger().warning(f"{self.name}: no reading for {silent:.1f} s; holding "
                                      "still (zero command) until readings return")
            self._send(self.readings.last + 1, 0.0, 0.0)

    def _stall(self) -> None:
        """Test-only fault: block this callback (the process lives) until shutdown."""
        self.get_logger().error(f"{self.name}: fault_stall_at_s reached; stalling")
        while rclpy.ok():
            time.sleep(0.05)

    def _on_reading(self, stamp: int, colour: Image, proximity: LaserScan) -> None:
        self.last_reading_at = time.monotonic()
        if self.holding:
            self.holding = False
            self.get_logger().info(f"{self.name}: readings are back")
        stall = self.runtime.fault_stall_at_s
        if stall > 0 and stamp >= round(stall * 1e9):
            self._stall()
            return
        if self.releasing:
            self._send(stamp, 0.0, 0.0)  # real-time mode only: a reading during a release
            return
        try:
            raw = codec.decode_colour_sensors(colour)
            angles, ranges = codec.decode_proximity(proximity)
        except MessageFormatError as err:
            self._fault(err)
            self._send(stamp, 0.0, 0.0)
            return
        if self.faults:
            self.get_logger().info(f"{self.name}: readings good again")
            self.faults.clear()
        u = controller.draw_uniforms(self.rng, np.empty(controller.UNIFORMS_PER_STEP))
        new_memory, wheels, asks = controller.step(
            self.memory, controller.perceive(raw, self.spec), angles, ranges, u, self.dt,
            self.params, self.spec)
        if bool(asks):
            self.releasing = True
            future = self.release_client.call_async(Trigger.Request())
            future.add_done_callback(lambda f: self._on_released(f, stamp, new_memory))
            return
        self.memory = new_memory
        self._send(stamp, float(wheels[0]), float(wheels[1]))

    def _on_released(self, future: Future, stamp: int, new_memory: Memory) -> None:
        """The arena's answer: taken, or (refused, no answer, an answer of no known kind) the
        robot asks again at its next reading."""
        self.releasing = False
        response = future.result()
        taken, why = False, "no answer"
        if response is not None:
            try:
                refusal = release.answer(response.success, response.message)
            except MessageFormatError as err:
                why = str(err)
            else:
                taken, why = release.taken(refusal), release.message(refusal)
        self.memory = controller.after_release(new_memory, self.memory, taken)
        if taken:
            self.get_logger().info(f"{self.name}: released repellent ({why})")
        else:
            self.get_logger().warning(f"{self.name}: release refused ({why}); will retry")
        self._send(stamp, 0.0, 0.0)

    def _send(self, stamp: int, left: float, right: float) -> None:
        self.cmd_pub.publish(codec.encode_wheel_cmd(stamp, left, right))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog="colcos-robot", description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="world YAML (default: the paper's world): "
                        "the robot runs its controller section at its control rate")
    parser.add_argument("--no-repellent", action="store_true",
                        help="never release repellent (single-pheromone ablation)")
    args = parser.parse_args(own_args(argv))
    try:
        world = world_config.load(args.config)
        if args.no_repellent:
            world = world_config.with_repellent(world, False)
    except (InterfaceError, ValueError, TypeError) as err:
        print(f"colcos-robot: {err}", file=sys.stderr)
        return 2
    return spin_node("colcos-robot", lambda: RobotNode(world.controller, world.dt), argv,
                     fatal=(InterfaceError,))


if __name__ == "__main__":
    sys.exit(main())
