"""The model is plain Python: no module of it imports rclpy."""

from __future__ import annotations

import subprocess
import sys

MODEL_MODULES = [
    "colcos_arena.field", "colcos_arena.screen", "colcos_arena.kinematics",
    "colcos_arena.collisions", "colcos_arena.sensors", "colcos_arena.referee",
    "colcos_arena.placement", "colcos_arena.trial", "colcos_experiments.engine", "colcos_arena.result",
    "colcos_interfaces_py.world", "colcos_robot.controller", "colcos_interfaces_py.codec",
    "colcos_interfaces_py.names", "colcos_interfaces_py.spec", "colcos_interfaces_py.seeding",
    "colcos_interfaces_py.settings", "colcos_runtime.dds", "colcos_robot.readings",
]


def test_model_modules_do_not_import_rclpy():
    code = ("import sys\n"
            f"for m in {MODEL_MODULES!r}: __import__(m)\n"
            "print(sorted(k for k in sys.modules if k == 'rclpy' or k.startswith('rclpy.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"
