"""bench/profile_ros.py sorts py-spy's collapsed stacks into the parts of the loop."""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import pytest

ROOT = "<module> (colcos-arena:6);main (colcos_arena/node/main.py:101)"
FINISH = (ROOT + ";LeanExecutor._spin_once_impl (colcos_interfaces_py/executor.py:73)"
          ";ArenaNode._finish_step (colcos_arena/node/arena.py:301)")


@pytest.fixture(scope="module")
def profile(bench_module: Callable[[str], ModuleType]) -> ModuleType:
    return bench_module("profile_ros")


def test_the_deepest_marked_frame_names_the_part(profile: ModuleType) -> None:
    lines = [
        # the simulation step under the node's callback: model
        FINISH + ";Simulation.advance (colcos_arena/sim.py:255);PyArray_Take (numpy.so) 7",
        # a publish from the node, down into Fast DDS: publish
        FINISH + ";Publisher.publish (rclpy/publisher.py:70);rcl_publish (librcl.so)"
                 ";eprosima::fastdds::dds::DataWriterImpl::write (libfastrtps.so.2.14) 5",
        # the node's own line: node, although main() in node/main.py sits at the root too
        FINISH + " 3",
        # blocked in the wait
        ROOT + ";LeanExecutor._wait (colcos_interfaces_py/executor.py:137)"
               ";rcl_wait (librcl.so);pthread_cond_timedwait (libc.so.6) 11",
        # nothing marked but the root: node (main() of node/main.py)
        ROOT + ";_overrides (colcos_arena/node/main.py:48) 1",
        # building the wait set is the executor's work, not waiting
        ROOT + ";LeanExecutor._wait (colcos_interfaces_py/executor.py:120)"
               ";rcl_wait_set_add_subscription (librcl.so) 13",
        # taking a message, then the callback it runs: take, then whatever the callback does
        ROOT + ";LeanExecutor._spin_once_impl (colcos_interfaces_py/executor.py:69)"
               ";Executor._take_subscription (rclpy/executors.py:396)"
               ";sensor_msgs__msg__joint_state__convert_to_py (libsensor_msgs.so) 17",
        ROOT + ";LeanExecutor._spin_once_impl (colcos_interfaces_py/executor.py:73)"
               ";Executor._take_subscription.<locals>._execute (rclpy/executors.py:406)"
               ";await_or_execute (rclpy/executors.py:111) 19",
        ROOT + ";LeanExecutor._spin_once_impl (colcos_interfaces_py/executor.py:73)"
               ";Executor._take_service.<locals>._execute (rclpy/executors.py:455)"
               ";Service.send_response (rclpy/service.py:68);rcl_send_response (librcl.so) 23",
        # no marker at all
        "<module> (x.py:1);f (x.py:2) 2",
        "",
    ]
    assert profile.parts(lines) == {
        "model: arena simulation, referee, records (numpy)": 7,
        "publish: rclpy + Fast DDS write": 5 + 23,
        "node: arena Python (referee, bookkeeping)": 4,
        "waiting (blocked in rcl_wait)": 11,
        "executor: rclpy / LeanExecutor Python": 13 + 19,
        "take: rclpy take + conversion to Python": 17,
        "other": 2,
    }
