"""The arena node's ROS parameters: the world's knobs and the process's own settings, both
declared from settings records (``colcos_runtime.parameters``)."""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node

from colcos_arena.node import pacing
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.settings import replace_path, setting
from colcos_interfaces_py.world import WorldConfig
from colcos_runtime.parameters import Knob, declare_knobs, refuse_unknown_parameters

KNOBS = [
    Knob("seed", ("trial.seed",)),
    Knob("robots", ("robots.count",)),
    Knob("sigma_a", ("attractive.sigma_x_m", "attractive.sigma_y_m"),
         "sigma of the attractive pheromone (m), both axes"),
    Knob("sigma_r", ("repellent.sigma_x_m", "repellent.sigma_y_m"),
         "sigma of the repellent pheromone (m), both axes"),
    Knob("repellent", ("repellent.enabled",)),
    Knob("timing", ("trial.timing",)),
    Knob("mode", ("trial.mode",)),
    Knob("pose_timeout_s", ("trial.pose_timeout_s",)),
    Knob("sensing", ("trial.sensing",)),
    Knob("t_out_s", ("trial.t_out_s",)),
    Knob("control_rate_hz", ("trial.control_rate_hz",)),
    Knob("response_timeout_s", ("trial.response_timeout_s",)),
    Knob("startup_timeout_s", ("trial.startup_timeout_s",)),
]


@dataclass(frozen=True, kw_only=True)
class ArenaRun:
    """How the arena process runs a trial (its defaults are the command line's)."""

    out_dir: str = setting(".", "run directory for result.json and trajectory.csv (--out)",
                           source="--out")
    pace: float = setting(0.0, "lockstep: at most this many times real time, to watch a run "
                          "live (0: as fast as the robots answer; --pace)", lo=0.0,
                          hi=pacing.MAX_PACE, source="--pace")


RUN_KNOBS = [Knob(name, (name,)) for name in ArenaRun.__dataclass_fields__]


def declare(node: Node, config: WorldConfig, run: ArenaRun) -> tuple[WorldConfig, ArenaRun]:
    """Declare every parameter of the arena ``node`` (read-only, with the values given as
    defaults) and refuse undeclared ones; returns the world and the run as overridden.

    Raises:
        ConfigError: a parameter of the wrong type, out of range, or unknown.
    """
    config = world_config.with_overrides(config, declare_knobs(node, config, KNOBS))
    for path, value in declare_knobs(node, run, RUN_KNOBS).items():
        run = replace_path(run, path, value, "arena")
    refuse_unknown_parameters(node)
    return config, run
