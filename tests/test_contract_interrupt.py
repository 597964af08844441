"""SIGTERM as Ctrl-C for a long command that is no ROS node, and its exit status."""

from __future__ import annotations

import os
import signal

import pytest

from colcos_interfaces_py.interrupt import INTERRUPTED, sigterm_as_ctrl_c


def test_within_the_block_sigterm_raises_keyboard_interrupt() -> None:
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_ctrl_c():
            os.kill(os.getpid(), signal.SIGTERM)
            raise AssertionError("SIGTERM did not interrupt")


def test_the_handler_before_is_restored() -> None:
    seen: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:
        with sigterm_as_ctrl_c():
            pass
        os.kill(os.getpid(), signal.SIGTERM)
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_interrupted_is_the_exit_status_of_ctrl_c() -> None:
    assert INTERRUPTED == 128 + signal.SIGINT == 130
