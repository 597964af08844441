"""colcos-twin: the rig's physical world, emulated, for a rehearsal with the real drivers.

    colcos-twin --rig rig.yaml --world world.yaml --pty RUN/radio [--config twin.yaml]
                [--set radio.loss=0.05] [--hide robot_1:5:2] [--silent robot_2:10]
                [--radio robot_1=1 ...] [--report RUN/twin.json]
    colcos-twin rig-yaml --world world.yaml -o rig.yaml        # a rig YAML for that world
    colcos-twin bridge-yaml --config twin.yaml -o bridge.yaml  # the bridge's calibration
    colcos-twin report RUN                                     # RUN/rehearsal.json

The serial bridge opens ``--pty`` as its port (``colcos-serial-bridge --port RUN/radio``),
the tracker reads the camera topic, the display's surface topic is the screen's light.
``scripts/rehearse.sh`` starts all of it; ``docs/rig.md`` ("Rehearsal").
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import yaml

from colcos_interfaces_py import names, world
from colcos_interfaces_py.errors import InterfaceError
from colcos_interfaces_py.settings import from_mapping
from colcos_rig.bridge import BridgeSettings, parse_assignment
from colcos_rig.rig_config import load_rig_config, read_rig_config
from colcos_runtime.commands import dispatch
from colcos_runtime.rosmain import spin_node
from colcos_twin.camera import TwinCamera
from colcos_twin.config import read_twin_config
from colcos_twin.errors import TwinConfigError, TwinError
from colcos_twin.loop import TwinSetup
from colcos_twin.node import TwinNode


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colcos-twin", description=__doc__.splitlines()[0])
    p.add_argument("--rig", type=Path, required=True,
                   help="rig YAML (screen, robots' markers), the tracker's and display's")
    p.add_argument("--world", type=Path, required=True,
                   help="world YAML (robot count, start poses or placement, trial seed)")
    p.add_argument("--config", type=Path, help="twin YAML (camera, sensors, radio, faults)")
    p.add_argument("--pty", type=Path, required=True,
                   help="where to link the radio dongle's pseudo-terminal (the bridge's port)")
    p.add_argument("--radio", action="append", default=[], metavar="ROBOT=ID",
                   help="a robot's radio ID (default robot_i=i), as the bridge's --robot")
    p.add_argument("--report", type=Path, help="write the measurements here (JSON) on exit")
    add_twin_options(p)
    return p


def add_twin_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a key of the twin YAML, e.g. radio.loss=0.05")
    p.add_argument("--hide", action="append", default=[], metavar="ROBOT:FROM:FOR",
                   help="hide a robot's marker FOR s from FROM s after the trial starts")
    p.add_argument("--silent", action="append", default=[], metavar="ROBOT:FROM",
                   help="a robot's radio goes silent FROM s after the trial starts")


# Robot markers of a generated rig YAML: robot_i has ID FIRST_MARKER + i - 1 (above the
# calibration markers 0-3).
FIRST_MARKER = 10


def rig_yaml(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="colcos-twin rig-yaml",
                                description="a rig YAML for a world: its screen, robot_i "
                                f"with marker {FIRST_MARKER} + i - 1, DICT_4X4_50")
    p.add_argument("--world", type=Path, required=True)
    p.add_argument("-o", "--output", type=Path, required=True)
    args = p.parse_args(argv)
    try:
        cfg = world.load(args.world)
        data = {"arena": dataclasses.asdict(cfg.arena),
                "robots": {names.robot_name(i + 1): FIRST_MARKER + i
                           for i in range(cfg.robots.count)}}
        load_rig_config(data)  # the same checks as the tracker's
        args.output.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    except (InterfaceError, OSError) as err:
        print(f"colcos-twin rig-yaml: {err}", file=sys.stderr)
        return 2
    return 0


def bridge_yaml(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="colcos-twin bridge-yaml",
                                description="the serial bridge's calibration for the twin's "
                                "robots: colour gain and dark, IR response (what a lab "
                                "measures once per robot type)")
    p.add_argument("--config", type=Path, help="twin YAML")
    p.add_argument("-o", "--output", type=Path, required=True)
    add_twin_options(p)
    args = p.parse_args(argv)
    try:
        sensors = read_twin_config(args.config, args.set, args.hide, args.silent).sensors
        data = {"colour": {"gain": list(sensors.gain), "dark": list(sensors.dark)},
                "proximity": dataclasses.asdict(sensors.ir_response)}
        from_mapping(BridgeSettings, data, "bridge")  # the bridge's own checks
        args.output.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    except (InterfaceError, OSError) as err:
        print(f"colcos-twin bridge-yaml: {err}", file=sys.stderr)
        return 2
    return 0


def setup_of(args: argparse.Namespace) -> TwinSetup:
    """Everything the twin needs, checked before ROS starts (errors name the value)."""
    rig = read_rig_config(args.rig)
    config = read_twin_config(args.config, args.set, args.hide, args.silent)
    cfg = world.load(args.world)
    robots = sorted((r for r, _ in rig.robots), key=names.robot_index)
    expected = [names.robot_name(i + 1) for i in range(cfg.robots.count)]
    if robots != expected:
        raise TwinConfigError(f"rig robots {robots}: expected the world's {cfg.robots.count} "
                              f"robots {expected}")
    ids = dict(parse_assignment(text) for text in args.radio) if args.radio else {
        r: names.robot_index(r) for r in robots}
    if sorted(ids, key=names.robot_index) != robots:
        raise TwinConfigError(f"--radio gives {sorted(ids)}: expected every robot of the rig "
                              f"once ({robots})")
    TwinCamera.from_config(config, rig)  # refuses a camera that cannot see the screen
    if not args.pty.parent.is_dir():
        raise TwinConfigError(f"--pty {args.pty}: its directory does not exist")
    return TwinSetup(rig, cfg, config, ids, args.pty, args.report)


def report_main(argv: list[str]) -> int:
    from colcos_twin.report import report_main as run

    return run(argv)


def twin_main(argv: list[str], own: list[str]) -> int:
    args = parser().parse_args(own)
    try:
        setup = setup_of(args)
    except (InterfaceError, ValueError) as err:
        print(f"colcos-twin: {err}", file=sys.stderr)
        return 2
    return spin_node("colcos-twin", lambda: TwinNode(setup), argv,
                     fatal=(TwinError, OSError), close=TwinNode.close)


def main(argv: list[str] | None = None) -> int:
    return dispatch(sys.argv if argv is None else argv,
                    {"rig-yaml": lambda _, own: rig_yaml(own),
                     "bridge-yaml": lambda _, own: bridge_yaml(own),
                     "report": lambda _, own: report_main(own)}, twin_main)

if __name__ == "__main__":
    sys.exit(main())
