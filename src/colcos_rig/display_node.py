"""``colcos-display``: shows ``/arena/pheromone_image`` on the arena screen (pygame, full
screen), with the four calibration markers on top while ``calibration_markers`` is true.

Markers: parameter ``calibration_markers`` (start value, or set at run time) or the service
``~/show_calibration_markers`` (std_srvs/SetBool). ``~/save_screenshot`` (std_srvs/Trigger)
writes what the window holds to the PNG named by ``screenshot_path``. With
``surface_period_s`` > 0 the node publishes what the window holds on ``/display/surface``
(rgb8 Image) every that many seconds of wall time and after every redraw.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from std_srvs.srv import SetBool, Trigger

from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_interfaces_py.errors import ConfigError, InterfaceError, MessageFormatError
from colcos_runtime.commands import own_args
from colcos_runtime.rosmain import spin_node
from colcos_rig.rig_config import RigConfig, read_rig_config
from colcos_rig.screen_out import Screen, compose

NODE = names.DISPLAY_NODE
_FIXED = ("fullscreen", "screenshot_path", "event_rate_hz", "surface_period_s")
MAX_SURFACE_PERIOD_S = 60.0


class DisplayNode(Node):
    """Puts every pheromone image on the screen; overlays the calibration markers."""

    def __init__(self, config: RigConfig) -> None:
        super().__init__(NODE)
        self.config = config
        self.markers = bool(self.declare_parameter(
            "calibration_markers", False,
            ParameterDescriptor(description="draw the four corner markers for "
                                "'colcos-tracker calibrate' (can be set at run time)")).value)
        fullscreen = bool(self.declare_parameter(
            "fullscreen", True, ParameterDescriptor(description="full screen (else a window "
                                                    "of the arena's pixel size)",
                                                    read_only=True)).value)
        self.screenshot_path = str(self.declare_parameter(
            "screenshot_path", "colcos-display.png",
            ParameterDescriptor(description="PNG written by ~/save_screenshot",
                                read_only=True)).value)
        rate = float(self.declare_parameter(
            "event_rate_hz", 30.0, ParameterDescriptor(description="window event handling "
                                                       "rate", read_only=True)).value)
        try:
            period = float(self.declare_parameter("surface_period_s", 0.0, ParameterDescriptor(
                type=ParameterType.PARAMETER_DOUBLE, read_only=True,
                floating_point_range=[FloatingPointRange(from_value=0.0,
                                                         to_value=MAX_SURFACE_PERIOD_S)],
                description="> 0: publish what the screen shows on /display/surface "
                "(rgb8 Image) every this many seconds of wall time and after every redraw "
                "(remote monitoring, the twin); 0: off")).value)
        except (ParameterException, TypeError) as err:
            raise ConfigError(f"parameter surface_period_s: {err}") from err
        self.add_on_set_parameters_callback(self._on_set)
        self.image: NDArray[np.uint8] | None = None
        self.bad = 0
        self.surface_pub = (self.create_publisher(Image, names.DISPLAY_SURFACE,
                                                  qos.DISPLAY_SURFACE_QOS)
                            if period > 0.0 else None)
        self.screen = Screen(config.arena, fullscreen=fullscreen, title="colcos arena")
        self._redraw()
        if period > 0.0:
            self.surface_timer = self.create_timer(
                period, self._publish_surface, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.sub = self.create_subscription(Image, names.PHEROMONE_IMAGE, self._on_image,
                                            qos.PHEROMONE_IMAGE_QOS)
        self.marker_srv = self.create_service(SetBool, "~/show_calibration_markers",
                                              self._on_markers)
        self.shot_srv = self.create_service(Trigger, "~/save_screenshot", self._on_screenshot)
        self.timer = self.create_timer(1.0 / rate, self._pump)
        surface = f"every {period:g} s" if period > 0.0 else "off"
        self.get_logger().info(f"display {config.arena.pixels_x}x{config.arena.pixels_y} px, "
                               f"fullscreen {fullscreen}, calibration markers {self.markers}, "
                               f"surface {surface}")

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name in _FIXED:
                return SetParametersResult(successful=False,
                                           reason=f"{p.name}: read-only; restart the display")
            if p.name == "calibration_markers":
                if p.type_ != Parameter.Type.BOOL:
                    return SetParametersResult(successful=False, reason="calibration_markers: "
                                               f"{p.value!r} is not a bool")
                self.markers = bool(p.value)
                if hasattr(self, "screen"):
                    self._redraw()
        return SetParametersResult(successful=True)

    def _on_image(self, msg: Image) -> None:
        try:
            image = codec.decode_rgb_image(msg)
            compose(image, self.config.arena, False, self.config.calibration,
                    self.config.tracker.dictionary)
        except (MessageFormatError, ValueError) as err:
            self.bad += 1
            self.get_logger().error(f"pheromone image not shown: {err}")
            return
        self.image = image
        self._redraw()

    def _on_markers(self, request: SetBool.Request, response: SetBool.Response
                    ) -> SetBool.Response:
        self.set_parameters([Parameter("calibration_markers", Parameter.Type.BOOL,
                                       bool(request.data))])
        response.success = True
        response.message = f"calibration markers {'shown' if self.markers else 'hidden'}"
        return response

    def _on_screenshot(self, request: Trigger.Request, response: Trigger.Response
                       ) -> Trigger.Response:
        try:
            self.screen.save(self.screenshot_path)
        except (OSError, RuntimeError) as err:  # pygame.error is a RuntimeError
            response.success = False
            response.message = f"cannot write {self.screenshot_path!r}: {err}"
            return response
        response.success = True
        response.message = self.screenshot_path
        return response

    def _redraw(self) -> None:
        self.screen.show(compose(self.image, self.config.arena, self.markers,
                                 self.config.calibration, self.config.tracker.dictionary))
        self._publish_surface()

    def _publish_surface(self) -> None:
        if self.surface_pub is not None:
            self.surface_pub.publish(codec.encode_rgb_image(
                self.screen.pixels(), self.get_clock().now().nanoseconds))

    def _pump(self) -> None:
        if not self.screen.pump():
            self.get_logger().info("window closed")
            raise KeyboardInterrupt

    def close(self) -> None:
        self.screen.close()


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog="colcos-display", description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="rig YAML (arena pixels, calibration "
                        "marker layout); the tracker's calibration must use the same one")
    args = parser.parse_args(own_args(argv))
    try:
        config = read_rig_config(args.config)
    except InterfaceError as err:
        print(f"colcos-display: {err}", file=sys.stderr)
        return 2
    return spin_node("colcos-display", lambda: DisplayNode(config), argv,
                     fatal=(InterfaceError,), close=lambda node: node.close())


if __name__ == "__main__":
    sys.exit(main())
