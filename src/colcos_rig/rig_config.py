"""The rig YAML: arena geometry, calibration layout, tracker settings, robot markers.

:func:`read_rig_config` reads the file shared by the display and the tracker;
:func:`get_dictionary` looks up the ArUco dictionary it names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import yaml

from colcos_interfaces_py import names
from colcos_interfaces_py.settings import from_mapping, setting
from colcos_interfaces_py.world import ArenaConfig
from colcos_rig.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class CalibrationLayout:
    """Where the screen shows the four calibration markers (shared by display and tracker).

    Marker ``ids[k]`` sits at corner k of the screen, counter-clockwise from the arena
    origin: bottom-left (x = 0, y = 0), bottom-right, top-right, top-left of the image.
    """

    ids: tuple[int, int, int, int] = setting((0, 1, 2, 3), "marker IDs at the arena corners "
                                             "(0,0), (W,0), (W,H), (0,H)", lo=0, hi=999)
    size_px: int = setting(160, "side of each calibration marker in screen pixels "
                           "(black border included)", lo=16, hi=4096)
    margin_px: int = setting(60, "screen edge to the marker's outer edge, px (white quiet "
                             "zone drawn around it)", lo=0, hi=4096)
    quiet_px: int = setting(32, "white border around each marker, px (<= margin_px)",
                            lo=0, hi=4096)


@dataclass(frozen=True, kw_only=True)
class TrackerSettings:
    """Marker dictionary, robot marker size and timing of the tracker."""

    dictionary: str = setting("DICT_4X4_50", "OpenCV ArUco dictionary (cv2.aruco.DICT_*)")
    marker_size_m: float = setting(0.03, "side of a robot's marker (black border included)",
                                   lo=0.001, hi=1.0, source="chosen: fits a 4 cm robot")
    size_tolerance: float = setting(0.25, "accepted relative deviation of a detected marker's "
                                    "side from marker_size_m", lo=0.0, hi=1.0)
    lost_after_s: float = setting(0.5, "a robot not seen for this long (image time) is "
                                  "reported lost", lo=0.0, lo_open=True, hi=3600.0)
    marker_height_m: float = setting(0.0, "height of the robots' markers above the screen "
                                     "(parallax correction; needs camera_position_m)",
                                     lo=0.0, hi=1.0)
    camera_position_m: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), "camera centre in the arena frame (z up, > marker height); "
        "used only when marker_height_m > 0", lo=-100.0, hi=100.0)


@dataclass(frozen=True, kw_only=True)
class RigConfig:
    """The rig YAML: arena geometry, calibration layout, tracker settings, robot markers."""

    arena: ArenaConfig = field(default_factory=ArenaConfig)
    calibration: CalibrationLayout = field(default_factory=CalibrationLayout)
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    robots: tuple[tuple[str, int], ...] = ()

    def __post_init__(self) -> None:
        ids = self.calibration.ids
        if len(set(ids)) != 4:
            raise ConfigError(f"rig calibration.ids {list(ids)}: expected 4 different IDs")
        size = dictionary_size(self.tracker.dictionary)
        for marker in ids:
            if marker >= size:
                raise ConfigError(f"rig calibration.ids: marker {marker} is not in "
                                  f"{self.tracker.dictionary} (IDs 0 .. {size - 1})")
        seen: dict[int, str] = {}
        for robot, marker in self.robots:
            try:
                names.robot_index(robot)
            except ValueError as err:
                raise ConfigError(f"rig robots: {err}") from err
            if isinstance(marker, bool) or not isinstance(marker, int) or not 0 <= marker < size:
                raise ConfigError(f"rig robots.{robot} = {marker!r}: expected a marker ID "
                                  f"0 .. {size - 1} of {self.tracker.dictionary}")
            if marker in ids:
                raise ConfigError(f"rig robots.{robot} = {marker}: that ID is a calibration "
                                  f"marker ({list(ids)})")
            if marker in seen:
                raise ConfigError(f"rig robots.{robot} = {marker}: already {seen[marker]}'s")
            seen[marker] = robot
        layout = self.calibration
        if layout.quiet_px > layout.margin_px:
            raise ConfigError(f"rig calibration.quiet_px {layout.quiet_px} must be <= "
                              f"margin_px {layout.margin_px}")
        span = 2 * (layout.margin_px + layout.size_px)
        if span > min(self.arena.pixels_x, self.arena.pixels_y):
            raise ConfigError(f"rig calibration: two markers of {layout.size_px} px with "
                              f"margins {layout.margin_px} px do not fit a "
                              f"{self.arena.pixels_x}x{self.arena.pixels_y} screen")


def dictionary_size(name: str) -> int:
    """Number of markers of an ArUco dictionary name (error naming the valid ones)."""
    return int(get_dictionary(name).bytesList.shape[0])


def get_dictionary(name: str) -> cv2.aruco.Dictionary:
    """The predefined ArUco dictionary ``name``, e.g. ``DICT_4X4_50``."""
    if not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
        valid = ", ".join(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
        raise ConfigError(f"ArUco dictionary {name!r}: expected one of {valid}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def load_rig_config(data: Any, where: str = "rig") -> RigConfig:
    """RigConfig of a YAML mapping: sections arena, calibration, tracker, robots."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} = {data!r}: expected a mapping of sections")
    valid = ("arena", "calibration", "robots", "tracker")
    unknown = sorted(set(map(str, data)) - set(valid))
    if unknown:
        raise ConfigError(f"unknown key {where}.{unknown[0]}; valid keys of {where}: "
                          f"{', '.join(valid)}")
    robots = data.get("robots") or {}
    if not isinstance(robots, Mapping):
        raise ConfigError(f"{where}.robots = {robots!r}: expected a mapping robot_<n>: id")
    return RigConfig(arena=from_mapping(ArenaConfig, data.get("arena"), f"{where}.arena"),
                     calibration=from_mapping(CalibrationLayout, data.get("calibration"),
                                              f"{where}.calibration"),
                     tracker=from_mapping(TrackerSettings, data.get("tracker"),
                                          f"{where}.tracker"),
                     robots=tuple((str(k), v) for k, v in robots.items()))


def read_rig_config(path: Path | None) -> RigConfig:
    """RigConfig of a YAML file (defaults without one)."""
    if path is None:
        return load_rig_config({})
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"rig config {str(path)!r} cannot be read: {err}") from err
    return load_rig_config(data)
