"""The world configuration (YAML): arena, pheromones, goals, robots, trial, controller.

Defaults are the paper's values where it gives them and the calibrated choices of
docs/parameters.md elsewhere; :func:`load` rejects unknown keys and bad values with a
message naming the key, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.settings import (
    check_record,
    from_mapping,
    replace_path,
    setting,
    to_plain,
)
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.controller_params import (
    Channel,
    ControllerParams,
    release_follows_repellent,
)

# Paper IV-C: goal grids 2x1 ... 4x3 for N = 2 ... 12 (columns along x, rows along y).
PAPER_GRIDS = {2: (2, 1), 4: (2, 2), 6: (3, 2), 8: (4, 2), 10: (5, 2), 12: (4, 3)}


class Timing(enum.Enum):
    """How the arena paces the control loop."""

    LOCKSTEP = "lockstep"
    REALTIME = "realtime"


class Sensing(enum.Enum):
    """What the simulated colour sensors read."""

    SCREEN = "screen"  # the rendered 8-bit screen, saturating, at the sensor's pixel (rig)
    ANALYTIC = "analytic"  # the raw field at the sensor's point (paper's simulation)


class ArenaMode(enum.Enum):
    """Where poses and readings come from."""

    SIM = "sim"  # the arena simulates physics, colour sensors and proximity
    RIG = "rig"  # poses from /<robot>/tracked_pose (a tracker); sensors on the real robots


@dataclass(frozen=True, kw_only=True)
class ArenaConfig:
    width_m: float = setting(1.43, "arena length along x", lo=0.05, hi=1000.0,
                             source="paper III-A")
    height_m: float = setting(0.80, "arena width along y", lo=0.05, hi=1000.0,
                              source="paper III-A")
    pixels_x: int = setting(1920, "screen columns (along x)", lo=4, hi=16384,
                            source="digest: 65-inch 16:9 panel")
    pixels_y: int = setting(1080, "screen rows (along y)", lo=4, hi=16384,
                            source="digest: 65-inch 16:9 panel")


class Emission(enum.Enum):
    """How a deposit enters the field."""

    INSTANT = "instant"  # all of K at once, at the release (the paper's case)
    CONTINUOUS = "continuous"  # K per second from the release on (an emitter)


class Source(enum.Enum):
    """Where an extra species' deposits are."""

    GOALS = "goals"  # on every goal, from t = 0
    RELEASE = "release"  # where a robot releases (with the repellent)
    POINTS = "points"  # at the species' listed points, each from its own time


@dataclass(frozen=True, kw_only=True)
class PheromoneConfig:
    sigma_x_m: float = setting(0.06, "sigma_x of eq. 1", lo=0.001, hi=10.0,
                               source="paper IV-C")
    sigma_y_m: float = setting(0.06, "sigma_y of eq. 1", lo=0.001, hi=10.0,
                               source="paper IV-C")
    rho: float = setting(0.0, "correlation rho of eq. 1 (0: no wind)", lo=-0.99, hi=0.99,
                         source="paper II-A")
    peak: float = setting(1.0, "a lone source's centre value as a fraction of full screen "
                          "level 255; sets K = peak * 2 pi sigma_x sigma_y sqrt(1 - rho^2)",
                          lo=0.0, hi=100.0, lo_open=True, source="chosen (CALIBRATION.md)")
    enabled: bool = setting(True, "whether this pheromone is used (false: the ablation)",
                            source="paper IV-B")
    cutoff_sigmas: float = setting(8.0, "sources farther than this many standard "
                                   "deviations (widest axis) add nothing: a dropped term "
                                   "is below exp(-c^2/2) of the peak (8: 1.3e-14)",
                                   lo=3.0, hi=1e6, source="chosen: exact to 8 bits "
                                   "(tests compare with no cut-off)")

    half_life_s: float | None = setting(None, "evaporation: a deposit's mass halves every "
                                        "this many seconds of sim time (null: never, the "
                                        "paper's case)", lo=0.0, hi=1e9, lo_open=True,
                                        source="ColCOSPhi (evaporation)")
    diffusion_m2_s: float = setting(0.0, "diffusion coefficient D: a deposit's variance "
                                    "grows by 2 D per second on both axes (0: none, the "
                                    "paper's case)", lo=0.0, hi=10.0,
                                    source="ColCOSPhi (diffusion)")
    emission: Emission = setting(Emission.INSTANT, "instant: K at the release; continuous: "
                                 "K per second from the release on (peak is then the centre "
                                 "value after 1 s without decay or diffusion)")

    @property
    def evolves(self) -> bool:
        """Whether the field changes with time (not the paper's static Gaussians)."""
        return (self.half_life_s is not None or self.diffusion_m2_s > 0.0
                or self.emission is Emission.CONTINUOUS)

    @property
    def k(self) -> float:
        """K of eq. 1, in full-scale units times m^2."""
        return self.peak * 2.0 * math.pi * self.sigma_x_m * self.sigma_y_m * math.sqrt(
            1.0 - self.rho ** 2)


@dataclass(frozen=True, kw_only=True)
class SpeciesConfig(PheromoneConfig):
    """A further pheromone species (beyond the goals' attractive and the released
    repellent one): drawn in a screen channel, its deposits at the goals, at releases or
    at listed points."""

    name: str = setting("species", "name (for logs and result.json)")
    channel: Channel = setting(Channel.GREEN, "screen channel it is drawn in; species on "
                               "the same channel add up before the screen saturates")
    source: Source = setting(Source.POINTS, "goals, release or points")
    points: tuple[tuple[float, float, float], ...] = setting(
        (), "source: points: deposits [[x, y, t0], ...] (m, m, s of sim time)", lo=0.0,
        hi=1e9)


def _repellent_default() -> PheromoneConfig:
    return PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3)


@dataclass(frozen=True, kw_only=True)
class GoalConfig:
    grid: tuple[int, int] | None = setting(None, "goal grid (columns along x, rows along y); "
                                           "null: the paper's grid for the robot count, or "
                                           "for a count without one the compact layout (one "
                                           "row for N <= 2, else two rows along x, more where "
                                           "two do not fit; goals spread evenly, longer rows "
                                           "first, every row centred)",
                                           lo=1, hi=1000, source="paper IV-C")
    spacing_m: tuple[float, float] = setting((0.22, 0.22), "grid spacing in x and y, "
                                             "centred in the arena", lo=0.0, hi=1000.0,
                                             lo_open=True, source="chosen (CALIBRATION.md)")
    positions: tuple[tuple[float, float], ...] | None = setting(
        None, "explicit goal positions [[x, y], ...] instead of a grid", lo=0.0, hi=1000.0)


@dataclass(frozen=True, kw_only=True)
class PlacementConfig:
    wall_clearance_m: float = setting(0.03, "robot edge to wall at the start", lo=0.0, hi=10.0,
                                      source="chosen (CALIBRATION.md)")
    gap_m: float = setting(0.02, "edge-to-edge gap between robots at the start", lo=0.0,
                           hi=10.0, source="chosen (CALIBRATION.md)")
    goal_clearance_m: float = setting(0.12, "robot centre to every goal at the start",
                                      lo=0.0, hi=10.0, source="chosen (CALIBRATION.md)")
    max_attempts: int = setting(100000, "rejection-sampling attempts before giving up",
                                lo=1, hi=10 ** 8)


@dataclass(frozen=True, kw_only=True)
class RobotsConfig:
    count: int = setting(6, "number of robots N", lo=1, hi=1000, source="paper IV-A")
    placement: PlacementConfig = PlacementConfig()
    poses: tuple[tuple[float, float, float], ...] | None = setting(
        None, "explicit start poses [[x, y, heading], ...] instead of seeded placement")


@dataclass(frozen=True, kw_only=True)
class TrialConfig:
    seed: int = setting(1, "trial seed: placement and every robot's stream derive from it",
                        lo=0, hi=2 ** 63 - 1)
    t_out_s: float = setting(900.0, "time-out T_out (sim time)", lo=0.0, hi=1e7, lo_open=True,
                             source="chosen (CALIBRATION.md)")
    control_rate_hz: float = setting(5.0, "control steps per second", lo=0.1, hi=1000.0,
                                     source="chosen (CALIBRATION.md)")
    mode: ArenaMode = setting(ArenaMode.SIM, "sim: simulated physics and sensors; rig: poses from "
                         "/<robot>/tracked_pose, no physics and no simulated sensors "
                         "(needs timing realtime)")
    timing: Timing = setting(Timing.LOCKSTEP, "lockstep (deterministic) or realtime")
    sensing: Sensing = setting(Sensing.SCREEN, "screen (rig mirror) or analytic field")
    success_tolerance_m: float = setting(0.11, "robot centre to goal for 'on the goal'",
                                         lo=0.0, hi=10.0, lo_open=True,
                                         source="chosen (CALIBRATION.md): half the goal "
                                                "spacing, so each stop counts for one goal")
    response_timeout_s: float = setting(2.0, "wall time a robot may take to answer a "
                                        "reading before it is marked unresponsive",
                                        lo=0.01, hi=3600.0,
                                        source="chosen: far above the ms round trip, "
                                               "within 2 s of a robot going silent")
    startup_timeout_s: float = setting(60.0, "wall time to wait for all robots to appear",
                                       lo=0.1, hi=3600.0,
                                       source="chosen: discovery takes up to ~3 s a process")
    pose_timeout_s: float = setting(1.0, "rig mode: wall time without a tracked pose after "
                                    "which a robot is reported lost (its release is refused)",
                                    lo=0.01, hi=3600.0,
                                    source="chosen: twice the tracker's lost_after_s")
    status_period_s: float = setting(1.0, "sim time between /arena/status messages",
                                     lo=0.0, hi=3600.0, lo_open=True)
    image_period_s: float = setting(1.0, "sim time between re-rendered screen images when "
                                    "a species evaporates, diffuses or emits (a static "
                                    "image changes only at releases)", lo=0.0, hi=1e7,
                                    lo_open=True, source="chosen")
    progress_period_s: float = setting(10.0, "sim time between progress lines in the log",
                                       lo=0.0, hi=1e7, lo_open=True)


@dataclass(frozen=True, kw_only=True)
class WorldConfig:
    arena: ArenaConfig = ArenaConfig()
    attractive: PheromoneConfig = PheromoneConfig()
    repellent: PheromoneConfig = _repellent_default()
    species: tuple[SpeciesConfig, ...] = setting((), "further pheromone species (each a "
                                                 "mapping of SpeciesConfig's keys)")
    goals: GoalConfig = GoalConfig()
    robots: RobotsConfig = RobotsConfig()
    trial: TrialConfig = TrialConfig()
    controller: ControllerParams = ControllerParams()

    def check(self) -> WorldConfig:
        """Cross-field checks (after all keys are set); returns self for chaining."""
        dt_ns = 1e9 / self.trial.control_rate_hz
        if abs(dt_ns - round(dt_ns)) > 1e-6:
            raise ConfigError(f"world.trial.control_rate_hz = {self.trial.control_rate_hz!r}: "
                              "expected a rate whose period is a whole number of ns")
        if self.trial.mode is ArenaMode.RIG and self.trial.timing is not Timing.REALTIME:
            raise ConfigError(f"world.trial.timing = {self.trial.timing.value!r} with "
                              "world.trial.mode = 'rig': expected 'realtime' (real robots "
                              "move on the wall clock; set trial.timing: realtime)")
        if not self.attractive.enabled:
            raise ConfigError("world.attractive.enabled = false: the attractive pheromone "
                              "marks the goals and cannot be disabled")
        if self.controller.release != self.repellent.enabled:
            raise ConfigError(f"world.controller.release = {self.controller.release!r} but "
                              f"world.repellent.enabled = {self.repellent.enabled!r}: expected both "
                              "the same (for the ablation set repellent.enabled: false, which "
                              "also stops releasing)")
        if self.robots.poses is not None and len(self.robots.poses) != self.robots.count:
            raise ConfigError(f"world.robots.poses has {len(self.robots.poses)} poses, "
                              f"expected world.robots.count = {self.robots.count}")
        if self.goals.grid is not None and self.goals.positions is not None:
            raise ConfigError("world.goals: grid and positions are both set; expected one")
        if self.robots.poses is not None:
            _check_poses(self.robots.poses, self.arena)
        drawn = {Channel.BLUE} | ({Channel.RED} if self.repellent.enabled else set()) \
            | {sp.channel for sp in self.species
               if sp.enabled and (sp.source is not Source.RELEASE or self.repellent.enabled)}
        for key, channel in (("attractive_channel", self.controller.attractive_channel),
                             ("repellent_channel", self.controller.repellent_channel)):
            if channel not in drawn and (key == "attractive_channel" or self.controller.release):
                raise ConfigError(f"world.controller.{key} = {channel.value!r}: no pheromone "
                                  "is drawn in that channel (attractive: 'blue', repellent: "
                                  "'red', world.species: their channel); expected one of "
                                  + ", ".join(repr(c.value) for c in Channel if c in drawn))
        for i, sp in enumerate(self.species):
            where = f"world.species[{i}]"
            if not sp.enabled:
                continue
            if sp.source is Source.RELEASE and not self.repellent.enabled:
                raise ConfigError(f"{where}.source = 'release' with world.repellent.enabled = "
                                  "false: expected 'goals' or 'points' (robots release only "
                                  "with the repellent)")
            if (sp.source is Source.POINTS) != bool(sp.points):
                raise ConfigError(f"{where}.points has {len(sp.points)} points with "
                                  f"{where}.source = {sp.source.value!r}: expected points "
                                  "exactly when the source is 'points'")
            for j, (x, y, _) in enumerate(sp.points):
                if not (0.0 <= x <= self.arena.width_m and 0.0 <= y <= self.arena.height_m):
                    raise ConfigError(f"{where}.points[{j}] = {[x, y]}: expected a point "
                                      f"inside the {self.arena.width_m} x "
                                      f"{self.arena.height_m} m arena")
        return self

    @property
    def dt_ns(self) -> int:
        """Control period in integer nanoseconds (lockstep stamps are k * dt_ns)."""
        return round(1e9 / self.trial.control_rate_hz)

    @property
    def dt(self) -> float:
        return self.dt_ns / 1e9


def _check_poses(poses: tuple[tuple[float, float, float], ...], arena: ArenaConfig) -> None:
    """Explicit start poses must lie inside the walls and must not overlap."""
    r = DEFAULT_SPEC.radius_m
    for i, (x, y, _) in enumerate(poses):
        if not (r <= x <= arena.width_m - r and r <= y <= arena.height_m - r):
            raise ConfigError(f"world.robots.poses[{i}] = {[x, y]}: expected the robot "
                              f"(radius {r} m) inside the {arena.width_m} x {arena.height_m} m "
                              "arena")
        for j in range(i):
            d = math.hypot(x - poses[j][0], y - poses[j][1])
            if d < 2 * r:
                raise ConfigError(f"world.robots.poses[{i}] and [{j}] are {d:.4f} m apart: "
                                  f"expected >= {2 * r} m (robots may not overlap)")


def with_repellent(config: WorldConfig, enabled: bool) -> WorldConfig:
    """The config with the repellent pheromone (and the robots' releasing) on or off."""
    if not isinstance(enabled, bool):
        raise ConfigError(f"repellent.enabled = {enabled!r}: expected true or false")
    return dataclasses.replace(
        config, repellent=dataclasses.replace(config.repellent, enabled=enabled),
        controller=dataclasses.replace(config.controller, release=enabled))


def with_overrides(config: WorldConfig, overrides: dict[str, Any]) -> WorldConfig:
    """Apply ``{"trial.seed": 3, ...}``; ``repellent.enabled`` also switches releasing."""
    for key, value in overrides.items():
        if key in ("repellent.enabled", "controller.release"):
            config = with_repellent(config, value)
        else:
            config = replace_path(config, key, value, "world")
    return config.check()


def load(path: str | Path | None, overrides: dict[str, Any] | None = None) -> WorldConfig:
    """Read a world YAML (``None``: the defaults) and apply overrides."""
    data: Any = {}
    if path is not None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as err:
            raise ConfigError(f"config file {str(path)!r} cannot be read: {err}") from err
        try:
            data = yaml.safe_load(text) or {}
        except yaml.YAMLError as err:
            raise ConfigError(f"config file {str(path)!r} is not valid YAML: {err}") from err
    if isinstance(data, dict):
        data = release_follows_repellent(data)
    config = from_mapping(WorldConfig, data, "world")
    config = with_overrides(config, overrides or {})
    check_record(config, "world")
    return config.check()


def save(config: WorldConfig, path: str | Path) -> Path:
    """Write ``config`` as a world YAML with every key, which :func:`load` reads back equal."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump(to_plain(config), sort_keys=False), encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"config file {str(path)!r} cannot be written: {err}") from err
    return path
