"""rosmain.spin_node: a node's main from init to exit code (each case in a process of its
own, in the test's loopback-only domain)."""

from __future__ import annotations

import subprocess
import sys

from support import Processes

# A node whose timer shuts the context down (as a signal would) and then publishes, which
# rcl refuses with RCLError ("the publisher's context is invalid"); or, with RAISE, whose
# timer raises RCLError while the context is still valid.
_NODE = """
import sys
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
from colcos_runtime.rosmain import RCLError, spin_node

class Late(Node):
    def __init__(self):
        super().__init__("late_publisher")
        self.pub = self.create_publisher(String, "/late", 10)
        self.create_timer(0.05, self.tick)

    def tick(self):
        if sys.argv[1] == "raise":
            raise RCLError("rcl failed while the context was valid")
        rclpy.shutdown()
        try:
            self.pub.publish(String(data="after shutdown"))
        except RCLError:
            print("publish refused", flush=True)  # the case under test happened
            raise

sys.exit(spin_node("late", Late, ["late"], fatal=(RuntimeError,)))
"""


def _run(procs: Processes, case: str) -> subprocess.CompletedProcess[str]:
    return procs.run([sys.executable, "-c", _NODE, case], 60.0)


def test_publishing_after_a_shutdown_ends_the_node_cleanly_even_when_runtime_errors_are_fatal(
        procs):
    done = _run(procs, "shutdown")
    assert (done.returncode, done.stdout, done.stderr) == (0, "publish refused\n", "")


def test_an_rcl_error_while_the_context_is_valid_is_fatal(procs):
    done = _run(procs, "raise")
    assert (done.returncode, done.stderr) == (2, "late: rcl failed while the context was valid\n")
