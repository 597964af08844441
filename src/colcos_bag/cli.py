"""``colcos-bag``: record, play, inspect and recover rosbag2 bags (like ``ros2 bag``).

    colcos-bag record -o DIR [TOPIC ...] [--all] [--exclude REGEX] [--use-sim-time]
    colcos-bag play DIR [--rate R] [--topics T ...] [--clock [HZ]] [--loop]
    colcos-bag info DIR
    colcos-bag recover DIR

Exit codes: 0 done (a recording stopped by SIGINT/SIGTERM included), 1 failure,
2 bad input (a path that is not a bag, a bad option value).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from colcos_bag import errors
from colcos_bag.report import format_info, format_recovery
from colcos_runtime.commands import own_args

if TYPE_CHECKING:
    from rclpy.executors import Executor

    from colcos_bag.reader import BagInfo
    from colcos_bag.writer import BagWriter

_BAD_INPUT = 2
_FAILURE = 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="colcos-bag", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="record topics into a new bag")
    rec.add_argument("topics", nargs="*", metavar="TOPIC", help="absolute topic names")
    rec.add_argument("-o", "--output", type=Path, required=True,
                     help="bag directory to create (must not exist)")
    rec.add_argument("-a", "--all", action="store_true", help="record every topic, also "
                     "ones that appear later (hidden /_ topics only when named)")
    rec.add_argument("--exclude", metavar="REGEX", help="do not record topics matching this "
                     "regular expression (searched anywhere in the name)")
    rec.add_argument("--use-sim-time", action="store_true",
                     help="timestamps from /clock instead of the system clock")
    rec.add_argument("--matched-file", type=Path, metavar="FILE",
                     help="keep FILE listing, one a line, every topic whose publishers the "
                     "recorder has all matched (rewritten atomically as it grows; created "
                     "empty at start): what a launcher waits on before starting a trial")
    rec.add_argument("--chunk-size", type=int, default=768 * 1024, metavar="BYTES",
                     help="MCAP chunk size (default 786432)")
    rec.add_argument("--flush-period", type=float, default=1.0, metavar="S",
                     help="write the chunk in progress to disk at least this often "
                          "(default 1 s; bounds what a SIGKILL loses)")
    rec.add_argument("--drain", type=float, default=5.0, metavar="S",
                     help="after SIGINT/SIGTERM, keep taking delivered messages until none "
                          "arrives for 0.3 s, for at most S seconds (default 5)")
    play = sub.add_parser("play", help="republish a bag's messages with their timing")
    play.add_argument("bag", type=Path)
    play.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (default 1)")
    play.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    play.add_argument("--clock", nargs="?", const=40.0, type=float, metavar="HZ",
                      help="publish /clock with the playback time (default 40 Hz); the "
                           "bag's own /clock is then not replayed")
    play.add_argument("-l", "--loop", action="store_true", help="play again and again")
    play.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                      help="wait up to S seconds until every played topic has a subscriber "
                      "(then 1 s for the subscribers' side of discovery)")
    play.add_argument("--start-paused", action="store_true", help=argparse.SUPPRESS)
    info = sub.add_parser("info", help="duration, topics, types and counts of a bag")
    info.add_argument("bag", type=Path)
    recover = sub.add_parser("recover", help="rebuild a bag whose recorder was killed")
    recover.add_argument("bag", type=Path)
    return parser


def _positive(value: float, what: str) -> None:
    if not value > 0:
        raise errors.BagError(f"{what} {value!r} must be > 0")


def _drain(executor: Executor, writer: BagWriter, seconds: float) -> None:
    """After the stop signal: take what DDS has already delivered, until nothing arrives
    for 0.3 s (at most ``seconds``). A recorder that lags a fast lockstep run by a moment
    would otherwise close the bag without the trial's last messages."""
    deadline = time.monotonic() + seconds
    quiet_since, count = time.monotonic(), writer.summary.message_count
    while time.monotonic() < deadline and time.monotonic() - quiet_since < 0.3:
        executor.spin_once(timeout_sec=0.05)
        if writer.summary.message_count != count:
            quiet_since, count = time.monotonic(), writer.summary.message_count


def _record(args: argparse.Namespace, argv: list[str]) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from colcos_bag.recorder import RecorderNode
    from colcos_bag.selection import TopicSelection
    from colcos_bag.writer import BagWriter
    from colcos_runtime import rosmain

    selection = TopicSelection.of(args.topics, args.all, args.exclude)
    _positive(args.flush_period, "--flush-period")
    _positive(args.chunk_size, "--chunk-size")
    stop = {"signal": 0}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop["signal"] = signum  # only a flag: a write in progress is never cut

    # Our own handlers: rclpy's would raise inside a callback, in the middle of a write.
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rosmain.init(argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    writer = BagWriter(args.output, chunk_bytes=args.chunk_size)
    try:
        node = RecorderNode(writer, selection, use_sim_time=args.use_sim_time,
                            flush_period_s=args.flush_period, matched_file=args.matched_file)
        executor = rosmain.executor_for(node)
        while not stop["signal"]:
            executor.spin_once(timeout_sec=0.1)
        _drain(executor, writer, args.drain)
        node.finish()
    finally:
        path = writer.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    why = signal.Signals(stop["signal"]).name if stop["signal"] else "stopped"
    print(f"colcos-bag: recording stopped ({why}); bag closed: {path}")
    print(format_info(_info(args.output)))
    return 0


def _info(path: Path) -> BagInfo:
    from colcos_bag.reader import bag_info
    return bag_info(path)


def _play(args: argparse.Namespace, argv: list[str]) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from colcos_bag.player import PlayerNode, PlayOptions
    from colcos_runtime import rosmain

    _positive(args.rate, "--rate")
    if args.clock is not None:
        _positive(args.clock, "--clock")
    options = PlayOptions(rate=args.rate, topics=tuple(args.topics or ()),
                          clock_hz=args.clock, loop=args.loop,
                          wait_for_subscribers_s=args.wait_for_subscribers)
    rosmain.init(argv)
    node = None
    try:
        node = PlayerNode(args.bag, options)
        node.play()
    except (KeyboardInterrupt, ExternalShutdownException):
        print("colcos-bag: playback interrupted", file=sys.stderr)
        return 130
    finally:
        if node is not None:
            print(f"colcos-bag: published {node.published} messages from {args.bag}")
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _recover(args: argparse.Namespace) -> int:
    from colcos_bag.recover import recover

    print(format_recovery(recover(args.bag)))
    print(format_info(_info(args.bag)))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    args = _parser().parse_args(own_args(argv))
    try:
        if args.command == "record":
            return _record(args, argv)
        if args.command == "play":
            return _play(args, argv)
        if args.command == "info":
            print(format_info(_info(args.bag)))
            return 0
        return _recover(args)
    except (errors.NotABagError, errors.BagFormatError) as err:
        print(f"colcos-bag: {err}", file=sys.stderr)
        return _BAD_INPUT
    except errors.BagError as err:
        print(f"colcos-bag: {err}", file=sys.stderr)
        return _BAD_INPUT if args.command == "record" else _FAILURE


if __name__ == "__main__":
    sys.exit(main())
