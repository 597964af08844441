"""The twin node's camera pipeline when a frame is not published: a lost wake-up (the frame
is rendered; it goes out late, with a warning) and a render that does not return (an error
naming where the camera thread is); the camera goes on after both. Each case is a twin
node in a process of its own, in the test's loopback-only domain, with the stall time
lowered to 0.3 s."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from support import ROOT

_TWIN = """
import dataclasses, json, sys, threading, time
from pathlib import Path
from colcos_interfaces_py import world
from colcos_rig.rig_config import load_rig_config
from colcos_runtime import rosmain
from colcos_twin import node as twin
from colcos_twin.camera import TwinCamera
from colcos_twin.config import read_twin_config

case, tmp = sys.argv[1], Path(sys.argv[2])
cfg = world.load(None, {"robots.count": 2, "goals.grid": [2, 1]})
rig = load_rig_config({"arena": dataclasses.asdict(cfg.arena),
                       "robots": {"robot_1": 10, "robot_2": 11}})
small = ["camera.image_width_px=640", "camera.image_height_px=360", "camera.focal_px=550"]
setup = twin.TwinSetup(rig, cfg, read_twin_config(None, small), {"robot_1": 1, "robot_2": 2},
                       tmp / "radio")
twin.CAMERA_STALL_S = 0.3
gate = threading.Event()
first: list[int] = []  # the stamp of the first exposure
real_render = TwinCamera.render

def render(self, *args, **kwargs):
    if case == "stuck" and not first:
        first.append(node.exposure[0])
        gate.wait(10.0)  # a render that does not return (until the gate opens)
    return real_render(self, *args, **kwargs)

TwinCamera.render = render
rosmain.init(["twin"])
node = twin.TwinNode(setup)
published: list[int] = []
real_publish = node.camera_pub.publish

def publish(msg):
    published.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
    real_publish(msg)

node.camera_pub.publish = publish
real_gc = node.frame_done

class DropFirst:  # the first frame's wake-up is lost
    def trigger(self):
        if not first:
            first.append(node.exposure[0])
            return
        real_gc.trigger()

if case == "lost":
    node.frame_done = DropFirst()
executor = rosmain.executor_for(node)

def spin(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)

spin(1.5)
before_release = len(published)
gate.set()
spin(1.5)
print(json.dumps({"stalls": node.camera_stalls, "first": first[0], "published": published,
                  "before_release": before_release}))
node.close()
node.destroy_node()
"""


def _twin(ros_env: dict[str, str], case: str, tmp_path: Path) -> tuple[dict, str]:
    script = tmp_path / "twin_case.py"  # a file, so that the stack shows its lines
    script.write_text(_TWIN, encoding="utf-8")
    done = subprocess.run([sys.executable, str(script), case, str(tmp_path)], env=ros_env,
                          cwd=ROOT, capture_output=True, text=True, timeout=90, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1]), done.stderr


def test_a_rendered_frame_whose_wake_up_is_lost_goes_out_late_and_the_camera_goes_on(
        ros_env, tmp_path: Path):
    report, log = _twin(ros_env, "lost", tmp_path)
    assert report["stalls"] == 1
    assert report["published"][0] == report["first"]  # the frame waited for, not lost
    # The camera goes on: about 30 frames in 3 s at 10 Hz idle, fewer on a loaded machine.
    assert len(report["published"]) >= 4
    assert report["published"] == sorted(set(report["published"]))
    # Looked at on the camera's 10 Hz ticks: 0.3-0.4 s after the exposure.
    assert re.search(r"camera: the frame exposed at \d+\.\d\d s was rendered but not published "
                     r"after 0\.[34] s \(its wake-up was lost\); publishing it now", log), log
    assert "is not rendered" not in log, log


def test_a_render_that_does_not_return_is_named_with_its_stack_and_the_camera_goes_on(
        ros_env, tmp_path: Path):
    report, log = _twin(ros_env, "stuck", tmp_path)
    assert report["stalls"] == 1
    assert report["before_release"] == 0  # nothing published while the render is stuck
    assert report["published"][0] == report["first"]
    assert len(report["published"]) >= 3  # about 15 frames in the 1.5 s after, idle
    assert re.search(r"camera: the frame exposed at \d+\.\d\d s is not rendered after 0\.[34] s; "
                     r"the camera thread is at:\n.*in _develop\n.*in render\n +gate\.wait\(10\.0\)",
                     log, re.DOTALL), log
    assert "wake-up was lost" not in log, log
