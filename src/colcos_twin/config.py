"""The twin's YAML: what the emulated physical world is like (camera, sensors, radio, faults).

Which robots exist, their markers, the screen and the dictionary come from the rig YAML the
tracker and the display read (``colcos_rig.rig_config``); the radio IDs from the serial
bridge's assignment; the bodies' start poses from the world file. This file holds only what
the hardware would be: the camera's pose and optics, the sensors' response, the radio's
impairments and the faults to rehearse. Every key is checked (``settings.from_mapping``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from colcos_interfaces_py.settings import from_mapping, setting
from colcos_rig.bridge import ProximityModel
from colcos_twin.errors import TwinConfigError


@dataclass(frozen=True, kw_only=True)
class CameraSettings:
    """The emulated camera above the screen: a pinhole at ``position_m`` (arena frame, z up)
    looking down, turned by ``tilt_deg`` about the arena's x axis and ``yaw_deg`` about the
    vertical, ``image_*_px`` pixels with focal length ``focal_px``."""

    image_width_px: int = setting(1920, "camera image width", lo=64, hi=8192)
    image_height_px: int = setting(1080, "camera image height", lo=64, hi=8192)
    rate_hz: float = setting(10.0, "camera frames a second (wall time)", lo=0.0,
                             lo_open=True, hi=240.0)
    position_m: tuple[float, float, float] = setting(
        (0.715, 0.40, 1.40), "camera centre in the arena frame (z up, above the screen)",
        lo=-100.0, hi=100.0)
    tilt_deg: float = setting(0.0, "rotation of the view about the arena's x axis "
                              "(0: straight down)", lo=-60.0, hi=60.0)
    yaw_deg: float = setting(0.0, "rotation of the view about the vertical", lo=-180.0,
                             hi=180.0)
    focal_px: float = setting(1650.0, "focal length in pixels (the default: 0.85 mm a pixel "
                              "at 1.4 m, a 3 cm marker 35 px wide)", lo=10.0, hi=100000.0)
    blur_sigma_px: float = setting(0.8, "Gaussian blur of each frame, px", lo=0.0, hi=10.0)
    noise_sigma: float = setting(3.0, "Gaussian noise of each frame, grey levels", lo=0.0,
                                 hi=100.0)


@dataclass(frozen=True, kw_only=True)
class SensorSettings:
    """How a colour sensor turns the screen's light into raw 16-bit counts, per channel
    (R, G, B): ``raw = gain * level + dark + noise`` (level 0-255 of the displayed frame
    under the sensor point); the bridge's colour calibration maps raw counts back. The front
    IR sensors read ``ir_ambient_counts`` with the emitter off, and that plus the reflection
    of ``ir_response`` with it on (``colcos_twin.light``)."""

    gain: tuple[float, float, float] = setting((128.0, 128.0, 128.0), "counts per screen "
                                               "level, R, G, B", lo=0.0, lo_open=True,
                                               hi=256.0)
    dark: tuple[float, float, float] = setting((0.0, 0.0, 0.0), "counts at level 0, R, G, B",
                                               lo=0.0, hi=30000.0)
    noise_counts: float = setting(0.0, "Gaussian noise of each count", lo=0.0, hi=5000.0)
    ir_ambient_counts: int = setting(40, "IR reading with the emitter off", lo=0, hi=60000)
    ir_response: ProximityModel = setting(
        ProximityModel(), "the IR sensors' reflection: ref_counts (emitter on - off) at "
        "ref_m, inverse-square; the bridge's proximity calibration decodes it (equal by "
        "default)")


@dataclass(frozen=True, kw_only=True)
class Hidden:
    """A robot's marker hidden from the camera (a hand over it) for a while."""

    robot: str = setting("robot_1", "the robot whose marker is hidden")
    from_s: float = setting(5.0, "from this long after the trial started (wall time)",
                            lo=0.0, hi=1e6)
    for_s: float = setting(2.0, "for this long", lo=0.0, lo_open=True, hi=1e6)


@dataclass(frozen=True, kw_only=True)
class Silent:
    """A robot whose radio goes silent (it answers nothing, takes no command) from a time."""

    robot: str = setting("robot_1", "the robot that goes silent")
    from_s: float = setting(5.0, "from this long after the trial started (wall time)",
                            lo=0.0, hi=1e6)


@dataclass(frozen=True, kw_only=True)
class RadioSettings:
    """The radio link's impairments, each frame on its own (robot → PC and PC → robot), and
    the robots' firmware watchdog (``colcos_twin.radio``)."""

    loss: float = setting(0.0, "probability that a frame is lost", lo=0.0, hi=1.0)
    corruption: float = setting(0.0, "probability that a frame has one byte changed",
                                lo=0.0, hi=1.0)
    latency_s: float = setting(0.0, "one-way delay of every frame", lo=0.0, hi=10.0)
    command_timeout_s: float = setting(0.6, "a robot that gets no MWS for this long stops "
                                       "its wheels by itself (firmware watchdog); 0: never",
                                       lo=0.0, hi=60.0,
                                       source="chosen: 3 control periods at 5 Hz")


@dataclass(frozen=True, kw_only=True)
class TwinConfig:
    """The twin YAML: sections camera, sensors, radio, hidden (a list), silent (a list),
    physics_rate_hz and seed."""

    camera: CameraSettings = field(default_factory=CameraSettings)
    sensors: SensorSettings = field(default_factory=SensorSettings)
    radio: RadioSettings = field(default_factory=RadioSettings)
    hidden: tuple[Hidden, ...] = ()
    silent: tuple[Silent, ...] = ()
    physics_rate_hz: float = 100.0
    seed: int = 0


_SECTIONS = ("camera", "hidden", "physics_rate_hz", "radio", "seed", "sensors", "silent")


def load_twin_config(data: Any, where: str = "twin") -> TwinConfig:
    """TwinConfig of a YAML mapping (TwinConfigError naming the key, the value and what was
    expected)."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise TwinConfigError(f"{where} = {data!r}: expected a mapping of sections")
    unknown = sorted(set(map(str, data)) - set(_SECTIONS))
    if unknown:
        raise TwinConfigError(f"unknown key {where}.{unknown[0]}; valid keys of {where}: "
                              f"{', '.join(_SECTIONS)}")

    def listed(key: str, cls: type[Any]) -> tuple[Any, ...]:
        items = data.get(key) or []
        if not isinstance(items, list):
            raise TwinConfigError(f"{where}.{key} = {items!r}: expected a list of mappings")
        return tuple(from_mapping(cls, item, f"{where}.{key}[{k}]")
                     for k, item in enumerate(items))

    rate = data.get("physics_rate_hz", 100.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 10 <= rate <= 2000:
        raise TwinConfigError(f"{where}.physics_rate_hz = {rate!r}: expected a number "
                              "10 .. 2000 (steps a second)")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise TwinConfigError(f"{where}.seed = {seed!r}: expected an integer >= 0")
    return TwinConfig(
        camera=from_mapping(CameraSettings, data.get("camera"), f"{where}.camera"),
        sensors=from_mapping(SensorSettings, data.get("sensors"), f"{where}.sensors"),
        radio=from_mapping(RadioSettings, data.get("radio"), f"{where}.radio"),
        hidden=listed("hidden", Hidden), silent=listed("silent", Silent),
        physics_rate_hz=float(rate), seed=seed)


def read_twin_config(path: Path | None, sets: Sequence[str] = (),
                     hidden: Sequence[str] = (), silent: Sequence[str] = ()) -> TwinConfig:
    """TwinConfig of a YAML file (defaults without one), with ``sets`` (``section.key=VALUE``,
    the value as YAML) and further faults (``hidden``: ``ROBOT:FROM_S:FOR_S``, ``silent``:
    ``ROBOT:FROM_S``) applied."""
    data: Any = {}
    if path is not None:
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as err:
            raise TwinConfigError(f"twin config {str(path)!r} cannot be read: {err}") from err
    if not isinstance(data, Mapping):
        return load_twin_config(data)
    data = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in data.items()}
    for text in sets:
        key, eq, value = text.partition("=")
        section, dot, name = key.partition(".")
        if not eq or not key:
            raise TwinConfigError(f"--set {text!r}: expected section.key=VALUE (e.g. "
                                  "radio.loss=0.05) or key=VALUE (seed=3)")
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise TwinConfigError(f"--set {text!r}: the value is not YAML ({err})") from err
        if dot:
            target = data.setdefault(section, {})
            if not isinstance(target, dict):
                raise TwinConfigError(f"--set {text!r}: {section} is not a section")
            target[name] = parsed
        else:
            data[section] = parsed
    data["hidden"] = list(data.get("hidden") or []) + [
        _fault(text, "--hide", ("robot", "from_s", "for_s")) for text in hidden]
    data["silent"] = list(data.get("silent") or []) + [
        _fault(text, "--silent", ("robot", "from_s")) for text in silent]
    return load_twin_config(data)


def _fault(text: str, flag: str, keys: tuple[str, ...]) -> dict[str, Any]:
    parts = text.split(":")
    if len(parts) != len(keys):
        raise TwinConfigError(f"{flag} {text!r}: expected {':'.join(k.upper() for k in keys)}"
                              f" (e.g. {'robot_1:5' + (':2' if len(keys) == 3 else '')})")
    try:
        return {keys[0]: parts[0], **{k: float(v) for k, v in zip(keys[1:], parts[1:])}}
    except ValueError:
        raise TwinConfigError(f"{flag} {text!r}: the times must be numbers (seconds)") from None
