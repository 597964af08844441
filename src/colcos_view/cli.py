"""The viewers' commands, one entry point each: ``colcos-view`` (a finished run or a bag in
Rerun's viewer, ``colcos_view.rerun_finished``; with ``--live`` the running deployment,
``colcos_view.rerun_live``), ``colcos-plot`` (a run's figures and video,
``colcos_view.plot``) and ``colcos-foxglove`` (the Foxglove bridge,
``colcos_view.foxglove_main``).

A command's module is loaded when it runs: a finished run's view and its figures need no
ROS node; the live view and the bridge are ROS nodes.
"""

from __future__ import annotations

import sys

from colcos_runtime.commands import dispatch

LIVE = "--live"
LIVE_USAGE = ("\nwith --live: watch the running deployment instead "
              "(colcos-view --live --help)")


def view(argv: list[str] | None = None) -> int:
    """``colcos-view``, dispatched on ``--live``; ``argv`` without the program (default
    ``sys.argv[1:]``)."""
    line = [sys.argv[0], *sys.argv[1:]] if argv is None else ["colcos-view", *argv]
    return dispatch(line, {}, _finished, flags={LIVE: _live})


def _live(line: list[str], own: list[str]) -> int:
    from colcos_view import rerun_live

    return rerun_live.main(line)


def _finished(line: list[str], own: list[str]) -> int:
    """A finished run's view, given every argument (it takes no ROS arguments)."""
    from colcos_view import rerun_finished

    try:
        return rerun_finished.main(line[1:])
    except SystemExit as done:
        if done.code == 0 and {"-h", "--help"} & set(own):
            print(LIVE_USAGE)
        raise


def plot(argv: list[str] | None = None) -> int:
    """``colcos-plot``; ``argv`` without the program (default ``sys.argv[1:]``)."""
    from colcos_view import plot as plot_command

    return plot_command.main(argv)


def foxglove(argv: list[str] | None = None) -> int:
    """``colcos-foxglove``; ``argv`` as ``sys.argv`` (the program first)."""
    from colcos_view import foxglove_main

    return foxglove_main.main(argv)


if __name__ == "__main__":
    sys.exit(view())
