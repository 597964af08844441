"""bench/profile_ros.py sorts py-spy's collapsed stacks into the parts of the loop."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
ROOT = "<module> (colcos-arena:6);main (colcos_arena/node.py:551)"
FINISH = (ROOT + ";LeanExecutor._spin_once_impl (colcos_interfaces_py/executor.py:73)"
          ";ArenaNode._finish_step (colcos_arena/node.py:391)")


@pytest.fixture(scope="module")
def profile() -> Iterator[ModuleType]:
    sys.path.insert(0, str(BENCH))
    try:
        yield importlib.import_module("profile_ros")
    finally:
        sys.path.remove(str(BENCH))


def test_the_deepest_marked_frame_names_the_part(profile: ModuleType) -> None:
    lines = [
        # the simulation step under the node's callback: model
        FINISH + ";Simulation.advance (colcos_arena/sim.py:255);PyArray_Take (numpy.so) 7",
        # a publish from the node, down into Fast DDS: publish
        FINISH + ";Publisher.publish (rclpy/publisher.py:70);rcl_publish (librcl.so)"
                 ";eprosima::fastdds::dds::DataWriterImpl::write (libfastrtps.so.2.14) 5",
        # the node's own line: node, although main() in node.py sits at the root too
        FINISH + " 3",
        # blocked in the wait
        ROOT + ";LeanExecutor._wait (colcos_interfaces_py/executor.py:137)"
               ";rcl_wait (librcl.so);pthread_cond_timedwait (libc.so.6) 11",
        # nothing marked but the root: node (main() of node.py)
        ROOT + ";_overrides (colcos_arena/node.py:520) 1",
        # no marker at all
        "<module> (x.py:1);f (x.py:2) 2",
        "",
    ]
    assert profile.parts(lines) == {
        "model: arena simulation, referee, records (numpy)": 7,
        "publish: rclpy + Fast DDS write": 5,
        "node: arena Python (referee, bookkeeping)": 4,
        "waiting (blocked in rcl_wait)": 11,
        "other": 2,
    }
