"""``colcos-view --live``: a running deployment in Rerun's viewer, as it runs.

    colcos-view --live [--world RUN_DIR/world.yaml] [--rate 10] [--sensors]
                       [--host 127.0.0.1] [--port 9090] [--grpc-port 9876]
    colcos-view --live --save live.rrd [...]    # a file for Rerun's desktop viewer; no server

The node (``names.LIVE_VIEW_NODE``) only watches the graph: a scene feed over the topics the
graph shows (looked up twice a second) and a steady-clock timer at ``--rate`` Hz that, when
something came, logs the scene (``rerun_log.log_scene``, the entities of a finished run's
view) at ``sim_time`` = the latest stamp, and each robot's wheel commands (with
``--sensors`` also its four colour sensors) at their own stamps. The recording streams to
the ``rerun`` server of the rerun-sdk wheel, whose web viewer and gRPC proxy bind to
``--host`` (127.0.0.1 unless given), or with ``--save`` into a file; Ctrl-C or SIGTERM
logs what is left, closes the recording and stops the server.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node

from colcos_interfaces_py import names, world
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.interrupt import sigterm_as_ctrl_c
from colcos_runtime.commands import own_args
from colcos_runtime.rosmain import spin_node
from colcos_view import graph, optional, rerun_log
from colcos_view.arguments import positive
from colcos_view.errors import MissingDependencyError
from colcos_view.feed import SceneFeed, live_scene
from colcos_view.rerun_server import RerunServer, add_server_arguments, rerun_binary
from colcos_view.scene import LiveScene

PROG = "colcos-view"
FLUSH_TIMEOUT_S = 10.0  # at the end: how long the last of the recording may take to go out


@dataclass(frozen=True)
class LiveOptions:
    """What ``colcos-view --live`` was asked for, besides where the recording goes."""

    rate_hz: float = 10.0  # the scene at most this often (steady clock)
    sensors: bool = False  # also every robot's colour sensors (one more topic per robot)
    discovery_period_s: float = 0.5

    @property
    def parts(self) -> tuple[str, ...]:
        """Each robot's time series (``/series/robot_i/<part>``)."""
        return rerun_log.SERIES_PARTS if self.sensors else ("wheels",)


class RerunLiveView(Node):
    """The live view (module docstring): logs ``scene``, fed from the graph, to ``rec``."""

    def __init__(self, rec: Any, scene: LiveScene, options: LiveOptions,
                 laid_out: Iterable[int] = ()) -> None:
        super().__init__(names.LIVE_VIEW_NODE)
        self.rec = rec
        self.rr = rerun_log.rerun_sdk()
        self.options = options
        self.feed = SceneFeed(self, scene, series=True)
        self.shown: dict[str, str] = {}  # topic: type
        self.states: dict[str, str] = {}  # robot: its state last logged
        self.laid_out = tuple(sorted(laid_out))  # the robots of the layout sent
        self.images_logged = 0
        self.scenes_logged = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.discovery_timer = self.create_timer(options.discovery_period_s, self.discover,
                                                 clock=steady)
        self.log_timer = self.create_timer(1.0 / options.rate_hz, self.log_now, clock=steady)
        self.get_logger().info(
            f"watching the graph: the scene at up to {options.rate_hz:g} Hz, every robot's "
            f"wheel commands{' and colour sensors' if options.sensors else ''}")
        self.discover()

    def discover(self) -> None:
        """Follow the scene's topics among those the graph shows now."""
        found = graph.changes(self.shown, self.get_topic_names_and_types(),
                              self.count_publishers)
        for topic in found.gone:
            self.shown.pop(topic)
        self.shown.update(found.appeared)
        self.feed.follow(self.shown, scene=True, image=True, sensors=self.options.sensors)

    def log_now(self) -> None:
        """The robots' new commands and readings, and the scene if anything changed."""
        series = self.feed.take_series()
        self._lay_out(set(series) | set(self.feed.scene.poses))
        for robot, taken in series.items():
            if len(taken.command_ns):
                rerun_log.log_commands(self.rec, self.rr, robot, _durations(taken.command_ns),
                                       taken.commands)
            if len(taken.reading_ns):
                rerun_log.log_counts(self.rec, self.rr, robot, _durations(taken.reading_ns),
                                     taken.counts)
        if not self.feed.changed:
            return
        self.feed.changed = False
        scene = self.feed.scene.scene()
        if self.feed.images == self.images_logged:
            scene = dataclasses.replace(scene, image=None)  # the screen as last logged
        self.images_logged = self.feed.images
        self.rec.set_time(rerun_log.TIMELINE, duration=np.timedelta64(self.feed.stamp_ns, "ns"))
        self.states = rerun_log.log_scene(self.rec, self.rr, scene, self.states)
        self.scenes_logged += 1

    def _lay_out(self, robots: Iterable[str]) -> None:
        """Send the layout again when robots beyond those laid out appear."""
        numbers = {names.robot_index(r) for r in robots} | set(self.laid_out)
        if numbers != set(self.laid_out):
            self.laid_out = tuple(sorted(numbers))
            self.rec.send_blueprint(rerun_log.blueprint(self.laid_out, self.options.parts))

    def close(self) -> None:
        """Log what came since the last tick, then flush and close the recording."""
        self.log_now()
        self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        self.rec.disconnect()


def _durations(stamps_ns: np.ndarray) -> np.ndarray:
    return stamps_ns.astype("timedelta64[ns]")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="watch a running deployment in "
                                "Rerun's viewer, as it runs",
                                usage=f"{PROG} --live [options] [--ros-args ...]",
                                epilog=optional.epilog(optional.RERUN))
    p.add_argument("--live", action="store_true", required=True,
                   help="watch the running deployment (the ROS graph of this ROS_DOMAIN_ID)")
    p.add_argument("run_dir", nargs="?", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--bag", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--world", type=Path, help="the deployment's world (RUN_DIR/world.yaml): "
                   "its arena and goals (default: the default arena, no goals drawn)")
    p.add_argument("--rate", type=positive("a rate > 0 (per second)", float), default=10.0,
                   help="log the scene at most this often (steady clock, default 10 Hz)")
    p.add_argument("--sensors", action="store_true", help="also every robot's four colour "
                   "sensors (blue and red levels) as time series")
    add_server_arguments(p, save_help="write the recording to this file instead of serving "
                         "it (for Rerun's desktop viewer)", shown="deployment",
                         grpc_help="the viewer and this process meet at")
    return p


def _live_scene(world_file: Path | None) -> tuple[LiveScene, int]:
    """The live scene of ``--world`` and its robot count (0 without a world)."""
    if world_file is None:
        return live_scene(None), 0
    if not world_file.is_file():
        raise ConfigError(f"--world {world_file}: no such file (expected a world YAML, "
                          "e.g. RUN_DIR/world.yaml)")
    return live_scene(world_file), world.load(world_file).robots.count


def main(argv: list[str] | None = None) -> int:
    """``colcos-view --live``; ``argv`` as ``sys.argv`` (the program first)."""
    argv = list(sys.argv if argv is None else argv)
    p = parser()
    args = p.parse_args(own_args(argv))
    given = [f"the run directory {args.run_dir}"] if args.run_dir is not None else []
    given += [f"--bag {args.bag}"] if args.bag is not None else []
    if given:
        p.error(f"--live and {' and '.join(given)}: give one or the other (--live watches "
                "a running deployment, a run directory or --bag shows a finished run)")
    try:
        rr = rerun_log.rerun_sdk()
        binary = None if args.save is not None else rerun_binary()  # serving needs it
    except MissingDependencyError as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return optional.MISSING_STATUS
    try:
        scene, robots = _live_scene(args.world)
    except ConfigError as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return 2
    options = LiveOptions(rate_hz=args.rate, sensors=args.sensors)
    laid_out = tuple(range(1, robots + 1))
    layout = rerun_log.blueprint(laid_out, options.parts)
    built: list[RerunLiveView] = []

    def spin(rec: Any, url: str | None = None) -> int:
        def make_node() -> RerunLiveView:
            built.append(RerunLiveView(rec, scene, options, laid_out))
            if url is not None:  # the view is up: open it
                print(f"open {url}", flush=True)
                print(f"{PROG}: serving the live view; Ctrl-C stops", file=sys.stderr,
                      flush=True)
            return built[0]
        code = spin_node(PROG, make_node, argv, fatal=(OSError, RuntimeError, ValueError),
                         close=RerunLiveView.close, no_node=rec.disconnect)
        if built:
            print(f"{PROG}: logged {built[0].scenes_logged} scenes", file=sys.stderr)
        return code

    if binary is None:  # --save
        rec = rr.RecordingStream(rerun_log.APPLICATION)
        try:
            rec.save(str(args.save), default_blueprint=layout)
        except RuntimeError as err:  # the file cannot be created
            print(f"{PROG}: --save {args.save}: {err}", file=sys.stderr)
            return 2
        code = spin(rec)
        if code == 0:
            print(f"wrote {args.save}")
        return code
    with tempfile.TemporaryDirectory(prefix="colcos-view-live-") as tmp:
        server: RerunServer | None = None
        try:
            with sigterm_as_ctrl_c():
                server = RerunServer.start(binary, args.host, args.port, args.grpc_port,
                                           Path(tmp) / "rerun.log")
                rec = rr.RecordingStream(rerun_log.APPLICATION)  # its threads after the fork
                rec.connect_grpc(server.proxy_url, default_blueprint=layout)
            return spin(rec, server.viewer_url)
        except OSError as err:
            print(f"{PROG}: {err}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            return 0
        finally:
            if server is not None:
                server.stop()

if __name__ == "__main__":
    sys.exit(main())
