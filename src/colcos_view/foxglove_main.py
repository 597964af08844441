"""colcos-foxglove: watch the ROS graph of a deployment (or a bag played back) in Foxglove.

Serves a Foxglove WebSocket on 127.0.0.1:8765 (``--host``, ``--port``); open it in Foxglove
or Lichtblick with "Open connection > Foxglove WebSocket" and import the layout
docs/foxglove/colcos.json.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


from colcos_interfaces_py import names, world
from colcos_interfaces_py.errors import InterfaceError
from colcos_interfaces_py.world import Timing
from colcos_runtime.commands import own_args
from colcos_runtime.rosmain import spin_node
from colcos_view import optional
from colcos_view.arguments import positive, tcp_port
from colcos_view.errors import MissingDependencyError
from colcos_view.foxglove_time import WALL_AFTER_S, TimeSource
from colcos_view.layout import layout_json

TIMES = {"auto": None, "sim": TimeSource.SIM, "wall": TimeSource.WALL}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colcos-foxglove", description=__doc__.splitlines()[0],
                                epilog=optional.epilog(optional.FOXGLOVE))
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default "
                   "127.0.0.1: this machine only; 0.0.0.0 opens it to the network)")
    p.add_argument("--port", type=tcp_port(0), default=8765, help="TCP port (default 8765)")
    p.add_argument("--world", type=Path, help="the deployment's world (RUN_DIR/world.yaml): "
                   "its goals in the scene (default: none drawn)")
    p.add_argument("--backlog", type=positive("an integer > 0", int), default=32,
                   help="messages queued per client before the oldest is dropped (default "
                   "32: a stalled client holds at most that many; its control messages "
                   "too, and one whose control queue fills is disconnected)")
    p.add_argument("--scene-rate", type=positive("a rate > 0 (per second)", float), default=10.0,
                   help="scene, transforms and JPEG at most this often (wall time, default 10)")
    p.add_argument("--jpeg-width", type=positive("a width > 0 (pixels)", int), default=480,
                   help="width of the screen's JPEG channel (default 480)")
    p.add_argument("--allow-publish", action="store_true",
                   help="let clients publish to ROS topics (CDR; off by default)")
    p.add_argument("--show-hidden", action="store_true",
                   help="advertise hidden topics too (names with a part starting with _)")
    p.add_argument("--layout", type=Path, metavar="FILE", help="write the Foxglove layout "
                   "(as docs/foxglove/colcos.json) to FILE and exit")
    p.add_argument("--layout-robot", default="robot_1", help="the robot the layout's plots "
                   "show (default robot_1)")
    p.add_argument("--time", choices=TIMES, default="auto", help="the clients' time: sim "
                   "(from /clock, nothing before its first message), wall, or auto (default:"
                   " the --world's timing, lockstep sim and realtime wall; without --world, "
                   f"sim once a /clock publisher is on the graph, wall after {WALL_AFTER_S:g}"
                   " s of topics without one)")
    p.add_argument("--check", action="store_true", help="check the options and that the "
                   "Foxglove SDK is installed, and exit (0: it would start)")
    return p


def clients_time(choice: str, timing: Timing | None) -> TimeSource | None:
    """The clients' time source for ``--time choice`` and the ``--world``'s ``timing`` (None:
    no world): auto is the world's (lockstep publishes /clock, real time does not), else
    None, left to the graph."""
    given = TIMES[choice]
    if given is not None or timing is None:
        return given
    return TimeSource.SIM if timing is Timing.LOCKSTEP else TimeSource.WALL


def _write_layout(path: Path, robot: str) -> int:
    try:
        robot = names.robot_name(names.robot_index(robot))
        path.write_text(layout_json(robot), encoding="utf-8")
    except (ValueError, OSError) as err:
        print(f"colcos-foxglove: {err}", file=sys.stderr)
        return 2
    print(f"colcos-foxglove: wrote {path} (Foxglove: Layouts > Import from file…)")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    args = parser().parse_args(own_args(argv))
    if args.layout is not None:
        return _write_layout(args.layout, args.layout_robot)
    if args.world is not None and not args.world.is_file():
        print(f"colcos-foxglove: --world {args.world}: no such file (expected a world "
              "YAML, e.g. RUN_DIR/world.yaml)", file=sys.stderr)
        return 2
    timing = None
    if args.world is not None:
        try:
            timing = world.load(args.world).trial.timing
        except InterfaceError as err:
            print(f"colcos-foxglove: --world {args.world}: {err}", file=sys.stderr)
            return 2
    try:
        optional.require("foxglove", optional.FOXGLOVE)
    except MissingDependencyError as err:
        print(f"colcos-foxglove: {err}", file=sys.stderr)
        return optional.MISSING_STATUS
    if args.check:
        return 0
    from colcos_view.bridge import FoxgloveBridge
    from colcos_view.foxglove_events import BridgeOptions

    options = BridgeOptions(host=args.host, port=args.port, backlog=args.backlog,
                            allow_publish=args.allow_publish, show_hidden=args.show_hidden,
                            world=args.world, scene_rate_hz=args.scene_rate,
                            jpeg_width_px=args.jpeg_width,
                            time=clients_time(args.time, timing))
    return spin_node("colcos-foxglove", lambda: FoxgloveBridge(options), argv,
                     fatal=(OSError, RuntimeError, ValueError), close=FoxgloveBridge.close)


if __name__ == "__main__":
    sys.exit(main())
