"""The twin node's camera pipeline when a frame is not published in time: a lost wake-up (the
frame is rendered; it goes out late, with a warning), a render that does not return (an
error naming where the camera thread is), and both; the camera goes on after each. Each
case is a twin node in a process of its own, in the test's loopback-only domain, with the
stall time lowered to 1 s."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

from support import Processes

_TWIN = """
import dataclasses, json, sys, threading, time
from pathlib import Path
from colcos_interfaces_py import world
from colcos_rig.rig_config import load_rig_config
from colcos_runtime import rosmain
from colcos_twin import loop, node as twin
from colcos_twin.camera import TwinCamera
from colcos_twin.config import read_twin_config

faults, tmp = sys.argv[1].split("+"), Path(sys.argv[2])
cfg = world.load(None, {"robots.count": 2, "goals.grid": [2, 1]})
rig = load_rig_config({"arena": dataclasses.asdict(cfg.arena),
                       "robots": {"robot_1": 10, "robot_2": 11}})
small = ["camera.image_width_px=640", "camera.image_height_px=360", "camera.focal_px=550"]
setup = loop.TwinSetup(rig, cfg, read_twin_config(None, small), {"robot_1": 1, "robot_2": 2},
                       tmp / "radio")
loop.CAMERA_STALL_S = 1.0
gate = threading.Event()
first: list[int] = []  # the stamp of the first exposure
real_render = TwinCamera.render

def render(self, *args, **kwargs):
    if not first:
        first.append(node.exposure.stamp)
        if "stuck" in faults:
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
    dropped = False

    def trigger(self):
        if not self.dropped:
            self.dropped = True
            return
        real_gc.trigger()

if "lost" in faults:
    node.frame_done = DropFirst()
executor = rosmain.executor_for(node)

def spin(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)

spin(2.0)
before_release = len(published)
gate.set()
spin(2.0)
print(json.dumps({"stalls": node.loop.camera_stalls, "first": first[0],
                  "published": published, "before_release": before_release}))
node.close()
node.destroy_node()
"""

WARNING = (r"camera: the frame exposed at \d+\.\d\d s is rendered but not yet published after "
           r"(\d+\.\d) s \(its wake-up is late or lost\); publishing it now")
ERROR = (r"camera: the frame exposed at \d+\.\d\d s is not rendered after (\d+\.\d) s; the "
         r"camera thread is at:\n(?:.*\n)*?.*in _develop\n.*\n.*in render\n +gate\.wait\(10\.0\)")


def _twin(procs: Processes, faults: str, tmp_path: Path) -> tuple[dict, str]:
    script = tmp_path / "twin_case.py"  # a file, so that the stack shows its lines
    script.write_text(_TWIN, encoding="utf-8")
    done = procs.run([sys.executable, str(script), faults, str(tmp_path)], 90.0)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1]), done.stderr


@pytest.mark.parametrize("faults", ["lost", "stuck", "stuck+lost"])
def test_a_frame_not_published_in_time_is_counted_once_named_and_the_camera_goes_on(
        procs, tmp_path: Path, faults):
    report, log = _twin(procs, faults, tmp_path)
    assert report["stalls"] == 1
    assert report["published"][0] == report["first"]  # the frame waited for, not lost
    assert report["published"] == sorted(set(report["published"]))
    # The camera goes on: about 20 frames in the last 2 s at 10 Hz idle, fewer under load.
    assert len(report["published"]) >= 4
    warnings = [float(w) for w in re.findall(WARNING, log)]
    errors = [float(e) for e in re.findall(ERROR, log)]
    if "stuck" in faults:
        assert report["before_release"] == 0  # nothing published while the render is stuck
        assert len(errors) == 1 and errors[0] >= 1.0, log  # once, with the stack
    else:
        assert errors == [], log
    if "lost" in faults:
        # Rendered, then its wake-up dropped: published from the camera's next tick.
        assert len(warnings) == 1 and warnings[0] >= 1.0, log
    else:
        assert warnings == [], log
