"""``colcos-arena``: the screen and the PC of the rig, simulated (ROS adapter of the trial).

The command line: the world YAML with ``--set`` overrides, ``--check`` and
``--save-config``, then one trial of the arena node; the exit code says how it ended
(0 done, 1 start-up timeout or crash, 2 bad configuration, 130 interrupted).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


from colcos_arena import placement, result
from colcos_arena.node import pacing
from colcos_arena.node.arena import ArenaNode
from colcos_arena.trial import Simulation
from colcos_interfaces_py import names
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.world import WorldConfig
from colcos_interfaces_py.errors import ConfigError, InterfaceError
from colcos_interfaces_py.interrupt import INTERRUPTED
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_runtime import rosmain
from colcos_runtime.commands import own_args


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="colcos-arena", description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="world YAML (default: the paper's world)")
    parser.add_argument("--out", type=Path, default=Path("."), help="run directory for "
                        "result.json (default: current directory)")
    parser.add_argument("--check", action="store_true", help="validate the configuration, "
                        "print the robot count, seed and timing, and exit")
    parser.add_argument("--record-interruption", choices=("launch",), help="write the "
                        "result.json of a run interrupted before this arena ran (the "
                        "configured world, interrupted in phase 'launch') and exit; "
                        "deploy.sh uses it so that every run directory says what happened")
    parser.add_argument("--save-config", type=Path, metavar="FILE", help="write the world "
                        "as configured (the YAML file with every --set applied, every key "
                        "written out) to FILE; the robots read the same file")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a world key, e.g. --set trial.seed=3 (YAML value)")
    parser.add_argument("--wait-for-listener", action="append", default=[], metavar="NODE",
                        help="do not start the trial before node NODE (e.g. a recorder) "
                        "subscribes to every topic the arena publishes (repeatable)")
    parser.add_argument("--wait-for-status-listener", action="append", default=[],
                        metavar="NODE",
                        help="do not start the trial before node NODE subscribes to "
                        f"{names.ARENA_STATUS}, e.g. {names.SERIAL_BRIDGE_NODE} in rig mode: "
                        "the bridge passes readings and commands only while the trial runs; "
                        "still absent trial.startup_timeout_s after every robot was there: exit "
                        "1 (repeatable)")
    parser.add_argument("--wait-for-recorder", action="store_true",
                        help=f"a recorder ({names.BAG_RECORDER_NODE}) takes part: the trial "
                        "starts once it listens to every topic the arena publishes, and in "
                        "lockstep a step is over only once it has every message of the step "
                        "(deploy.sh --record)")
    parser.add_argument("--pace", type=float, default=0.0, metavar="X",
                        help="lockstep: run the trial at most X times real time, e.g. 1 to "
                        "watch it live (the same trial; default 0: as fast as the robots "
                        "answer); the arena's pace parameter")
    return parser.parse_args(argv)


def _overrides(pairs: list[str]) -> dict[str, Any]:
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise ConfigError(f"--set {pair!r}: expected KEY=VALUE")
        out[key.strip()] = yaml.safe_load(value)
    return out


def record_interruption(config: WorldConfig, out: Path, phase: str) -> Path:
    """Write the result.json of a run interrupted before the arena node was up."""
    sim = Simulation(config, [config.trial.seed], DEFAULT_SPEC)
    return result.write(result.trial_record(sim, interrupted=True, phase=phase), out)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    args = _parse(own_args(argv))
    try:
        config = world_config.load(args.config, _overrides(args.set))
        placement.initial_poses(config, DEFAULT_SPEC)  # the goals and start poses fit
        pacing.check(args.pace, config.trial.timing)
    except InterfaceError as err:
        print(f"colcos-arena: {err}", file=sys.stderr)
        return 2
    if args.save_config is not None:
        try:
            world_config.save(config, args.save_config)
        except InterfaceError as err:
            print(f"colcos-arena: {err}", file=sys.stderr)
            return 2
    if args.record_interruption is not None:
        path = record_interruption(config, args.out, args.record_interruption)
        print(f"colcos-arena: wrote {path}", file=sys.stderr)
        return 0
    if args.check:
        print(f"robots {config.robots.count}\nseed {config.trial.seed}\n"
              f"timing {config.trial.timing.value}")
        return 0
    out = args.out

    def interrupted(node: ArenaNode | None) -> int:
        """SIGINT / SIGTERM: record what happened so far (still in start-up while the node
        was being built)."""
        if node is None:
            record_interruption(config, out, "start-up")
        else:
            node.interrupt()
        return INTERRUPTED

    return rosmain.spin_node(
        "colcos-arena", lambda: ArenaNode(
            config, out, tuple(args.wait_for_listener), wait_for_recorder=args.wait_for_recorder,
            pace=args.pace, status_listeners=tuple(args.wait_for_status_listener)),
        argv, fatal=(InterfaceError,), spin=ArenaNode.run, interrupted=interrupted)


if __name__ == "__main__":
    sys.exit(main())
