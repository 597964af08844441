"""``colcos-view``: a finished run (``colcos_experiments.view``) or, with ``--live``, the
running deployment (``colcos_view.rerun_live``) in Rerun's viewer.

The finished run's view is the lab's and needs no ROS; the live one is a ROS node, loaded
only for ``--live``.
"""

from __future__ import annotations

import sys

from colcos_experiments import view

ROS_ARGS = "--ros-args"
LIVE_USAGE = ("\nwith --live: watch the running deployment instead "
              "(colcos-view --live --help)")


def _own(args: list[str]) -> list[str]:
    """The arguments before the ROS ones."""
    return args[:args.index(ROS_ARGS)] if ROS_ARGS in args else args


def main(argv: list[str] | None = None) -> int:
    """Dispatch on ``--live``; ``argv`` without the program (default ``sys.argv[1:]``)."""
    args = list(sys.argv[1:] if argv is None else argv)
    own = _own(args)
    if "--live" in own:
        from colcos_view import rerun_live

        return rerun_live.main([sys.argv[0] if argv is None else "colcos-view", *args])
    try:
        return view.main(args)
    except SystemExit as done:
        if done.code == 0 and {"-h", "--help"} & set(own):
            print(LIVE_USAGE)
        raise


if __name__ == "__main__":
    sys.exit(main())
