"""How a long command is stopped, for every command that is no ROS node (a sweep, a study, a
viewer's server): SIGTERM ends it as Ctrl-C does (what is finished stays), and its exit
status says interrupted."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from types import FrameType

INTERRUPTED = 130  # the exit status of a command stopped by Ctrl-C or SIGTERM


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_as_ctrl_c() -> Iterator[None]:
    """Within the block SIGTERM raises KeyboardInterrupt; the handler before is restored."""
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
