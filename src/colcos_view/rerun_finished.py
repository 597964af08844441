"""colcos-view: scrub a finished run in Rerun's web viewer, offline, in a browser.

    colcos-view RUN_DIR [--host 127.0.0.1] [--port 9090] [--grpc-port 9876]
    colcos-view --bag BAG_DIR [--run RUN_DIR] [--robot I] [...]
    colcos-view RUN_DIR --save run.rrd        # a file for Rerun's desktop viewer; no server

It logs the run (``colcos_view.rerun_log``: the screen, goals, robots with their
states, sensors and trails, the released count and a log of state changes; from a bag also
one robot's sensors and wheel commands) on a ``sim_time`` timeline, then serves it with the
``rerun`` command of the rerun-sdk wheel: its web viewer over HTTP and its gRPC proxy, both
bound to ``--host`` (127.0.0.1 unless given), and prints the URL to open. Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from colcos_interfaces_py.interrupt import sigterm_as_ctrl_c
from colcos_view.bag_source import READ_ERRORS, add_source_arguments, load_source
from colcos_view import optional
from colcos_view.errors import MissingDependencyError
from colcos_view.rerun_log import log_run, rerun_sdk
from colcos_view.rerun_server import RerunServer, add_server_arguments, rerun_binary


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colcos-view", description=__doc__.splitlines()[0],
                                epilog=optional.epilog(optional.RERUN))
    add_source_arguments(p, "view this bag instead (the recorded screen, poses, one robot's "
                         "sensors and commands)",
                         "with --bag: whose sensors and commands to show (default 1)")
    add_server_arguments(p, save_help="write the recording to this file and exit (for "
                         "Rerun's desktop viewer: rerun FILE.rrd)", shown="run",
                         grpc_help="the viewer reads the recording from")
    return p


def serve(rrd: Path, host: str, web_port: int, grpc_port: int, binary: Path) -> int:
    """Serve ``rrd`` until Ctrl-C or SIGTERM; the exit status."""
    with sigterm_as_ctrl_c():
        try:
            with RerunServer.start(binary, host, web_port, grpc_port, rrd.with_suffix(".log"),
                                   rrd) as server:
                print(f"open {server.viewer_url}", flush=True)
                print("colcos-view: serving; Ctrl-C stops", file=sys.stderr, flush=True)
                return 0 if server.wait() == 0 else 1
        except OSError as err:
            print(f"colcos-view: {err}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            return 0


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        rerun_sdk()
        binary = None if args.save is not None else rerun_binary()  # serving needs it
    except MissingDependencyError as err:
        print(f"colcos-view: {err}", file=sys.stderr)
        return optional.MISSING_STATUS
    try:
        view, run = load_source(parser, args)
    except READ_ERRORS as err:
        print(f"colcos-view: {err}", file=sys.stderr)
        return 2
    trace = None if run is None else run.trace
    with tempfile.TemporaryDirectory(prefix="colcos-view-") as tmp:
        rrd = args.save or Path(tmp) / "run.rrd"
        rows = log_run(view, rrd, trace)
        print(f"colcos-view: logged {rows} rows of {view.title} to {rrd}", file=sys.stderr)
        if binary is None:  # --save
            print(f"wrote {rrd}")
            return 0
        return serve(rrd, args.host, args.port, args.grpc_port, binary)


if __name__ == "__main__":
    sys.exit(main())
