"""scripts/rehearse.sh end to end: every driver real (display, tracker with its calibration,
serial bridge, robots, arena in rig mode), only the physical world emulated (colcos-twin),
all in this test's loopback-only namespace."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import yaml
from sensor_msgs.msg import Image

from colcos_interfaces_py import codec, names
from colcos_interfaces_py.screen import pixel_of
from colcos_interfaces_py.world import ArenaConfig
from colcos_runtime import qos
from rosprobe import ThreadedParticipant
from support import ROOT, Processes

# Two robots facing their goals, 8 cm away: a trial of a few seconds of real time.
QUICK_WORLD = {
    "robots": {"count": 2, "poses": [[0.525, 0.40, 0.0], [0.905, 0.40, 3.14159]]},
    "goals": {"grid": [2, 1]},
    "trial": {"t_out_s": 60.0},
}
# robot_2 27.5 cm from its goal: robot_1 releases, and the trial goes on while its
# repellent reaches the display and its sensors.
LATER_WORLD = {**QUICK_WORLD, "robots": {
    "count": 2, "poses": [[0.525, 0.40, 0.0], [1.1, 0.40, 3.14159]]}}
# What a rehearsal with its 1280 x 720 camera (config/rehearsal-twin.yaml) keeps to, twice
# what it was measured to get (p99 0.5 mm and 0.9 deg with six robots).
POSITION_BOUND_MM = 1.0
HEADING_BOUND_DEG = 2.0


class Probe(ThreadedParticipant):
    """Records what the display shows, the screen the arena publishes and each robot's
    readings, each with its stamp (ns, the publisher's clock: the display's when it showed
    the frame, the bridge's when the telemetry arrived), which, unlike the arrival times at
    this probe, a busy probe cannot reorder."""

    def __init__(self, domain: int) -> None:
        super().__init__("rehearsal_probe", domain)
        self.surfaces: list[tuple[int, np.ndarray]] = []
        self.images: list[tuple[int, np.ndarray]] = []
        self.readings: dict[str, list[tuple[int, np.ndarray]]] = {"robot_1": [], "robot_2": []}
        self.node.create_subscription(
            Image, names.DISPLAY_SURFACE,
            lambda m: self.surfaces.append((stamp(m), codec.decode_rgb_image(m))),
            qos.DISPLAY_SURFACE_QOS)
        self.node.create_subscription(
            Image, names.PHEROMONE_IMAGE,
            lambda m: self.images.append((stamp(m), codec.decode_rgb_image(m))),
            qos.PHEROMONE_IMAGE_QOS)
        for robot, got in self.readings.items():
            self.node.create_subscription(
                Image, names.robot_topic(robot, names.COLOUR_SENSORS),
                lambda m, got=got: got.append((stamp(m), codec.decode_colour_sensors(m))),
                qos.SENSOR_QOS)
        self.start()


def stamp(msg: Image) -> int:
    return codec.stamp_ns(msg.header.stamp)


def rehearse(procs: Processes, tmp_path: Path, *args: str, probe: bool = False,
             world_data: dict = QUICK_WORLD) -> tuple[int, Path, Probe | None]:
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(world_data), encoding="utf-8")
    out = tmp_path / "run"
    watcher = Probe(int(procs.env["ROS_DOMAIN_ID"])) if probe else None
    try:
        done = procs.run([str(ROOT / "scripts" / "rehearse.sh"), "--config", str(world),
                          "--out", str(out), "--no-plot", *args], 240.0)
    finally:
        if watcher is not None:
            watcher.close()
    assert (out / "result.json").is_file(), done.stdout + done.stderr
    return done.returncode, out, watcher


def record_of(out: Path) -> tuple[dict, dict]:
    return (json.loads((out / "result.json").read_text()),
            json.loads((out / "rehearsal.json").read_text()))


def red_at(image: np.ndarray, xy: np.ndarray) -> int:
    row, col = pixel_of(np.asarray(xy, dtype=np.float64), ArenaConfig())
    return int(image[int(row), int(col), 0])


def test_a_lossy_rehearsal_with_a_hidden_marker_and_a_restarted_display_succeeds(
        procs, tmp_path):
    rc, out, probe = rehearse(procs, tmp_path, "--set", "radio.loss=0.05",
                              "--hide", "robot_2:3:2", "--restart-display", "0.5",
                              probe=True, world_data=LATER_WORLD)
    assert probe is not None
    result, rehearsal = record_of(out)
    assert rc == 0
    assert (result["success"], result["mode"], result["timing"]) == (True, "rig", "realtime")
    # The tracker, calibrated from a twin frame of the display's markers, against the truth.
    assert "corner residual" in (out / "logs" / "calibration.log").read_text()
    assert rehearsal["tracker_position_error_mm"]["n"] > 10
    assert rehearsal["tracker_position_error_mm"]["p99"] <= POSITION_BOUND_MM
    assert rehearsal["tracker_heading_error_deg"]["p99"] <= HEADING_BOUND_DEG
    assert rehearsal["camera_frames"]["tracked"] > 10
    # The hidden marker (robot_2's, on its longer way: robot_1's release is not refused as
    # lost): robot_2 lost once by the arena, tracked again. The arena started once the twin
    # and the bridge listened: the twin heard the first running status.
    assert json.loads((out / "twin.json").read_text())["start_heard_s"] == 0.0
    robot_2 = next(r for r in result["tracking"]["robots"] if r["name"] == "robot_2")
    assert (robot_2["times_lost"], robot_2["lost"], result["tracking"]["lost"]) == (1, False, [])
    assert rehearsal["lost_events"] == 1
    # The lossy radio: frames lost each way, none malformed on the way to the robots.
    radio = rehearsal["radio_frames"]
    assert radio["to_robot"]["lost"] > 0 and radio["to_pc"]["lost"] > 0
    assert radio["to_robot"]["bad"] == 0
    assert set(rehearsal["cpu"]) == {"twin", "display-restarted", "tracker", "bridge",
                                     "arena", "robot_1", "robot_2"}
    # The first robot to release (robot_1, unless the restarted display's black moment sent
    # it astray): its repellent on the screen the display shows, then in its telemetry.
    first = min(result["robots"], key=lambda r: r["release_time_s"])
    first_surface, last_surface = probe.surfaces[0][1], probe.surfaces[-1][1]
    final = np.array(first["position"])
    assert red_at(last_surface, final) > red_at(first_surface, final) + 50
    shown = next(t for t, s in probe.surfaces if red_at(s, final) > red_at(first_surface, final)
                 + 50)
    # By stamps: no reading is red before the arena's image with the repellent went out (the
    # display can show it only after that); readings after the display showed it are. (This
    # probe may miss some of the display's 6 MB frames under load, the twin not.)
    published = next(t for t, i in probe.images if red_at(i, final) > 50)
    assert published <= shown
    red = [(t, int(c[:, 0].max())) for t, c in probe.readings[first["name"]]]
    before = max((v for t, v in red if t < published), default=0)  # none yet: none red
    assert before < 50 * 128
    assert max(v for t, v in red if t > shown) > before + 50 * 128
    # The restarted display got the current image again (transient local): the last thing
    # it showed is the arena's image of that moment (the last one published before it).
    assert (out / "logs" / "display-restarted.log").is_file()
    last_t = probe.surfaces[-1][0]
    assert np.array_equal(last_surface, [i for t, i in probe.images if t <= last_t][-1])
    for name in ("rehearsal.json", "twin.json", "truth.csv", "calibration.yaml", "rig.yaml",
                 "bridge.yaml", "trajectory.csv"):
        assert (out / name).is_file(), name
    # The robots stood still until the trial began (the bridge passes readings only while it
    # runs): tracked at the world's start poses at t = 0; the twin's truth dates its rows from
    # the same start (0.04 m/s at most since).
    start = np.array(LATER_WORLD["robots"]["poses"])[:, :2]
    assert np.abs(first_rows(out / "trajectory.csv", 0.0)[1] - start).max() <= 1e-3
    t, truth = first_rows(out / "truth.csv", None)
    # The first frame exposed in the trial (10 Hz; under load frames due while one renders
    # are skipped).
    assert 0.0 <= t <= 2.0
    # The twin dates the start from a status it gets a moment later: up to 0.5 s off.
    assert np.hypot(*(truth - start).T).max() <= 0.04 * (t + 0.5) + 1e-3


def first_rows(path: Path, at: float | None) -> tuple[float, np.ndarray]:
    """(time, [robots, 2] x y) of a trajectory CSV's first rows (or those at time ``at``)."""
    with path.open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    t = float(rows[0]["time_s"]) if at is None else at
    picked = sorted((r["robot"], float(r["x_m"]), float(r["y_m"])) for r in rows
                    if float(r["time_s"]) == t)
    return t, np.array([[x, y] for _, x, y in picked])


def test_a_silent_radio_ends_the_trial_with_the_robot_unresponsive(procs, tmp_path):
    # Silent from 1.5 s into the trial: after its first answers (the bridge passes readings
    # once it hears the start), so the arena's 2 s response time-out applies; 27.5 cm from
    # its goal, it cannot get there first.
    rc, out, _ = rehearse(procs, tmp_path, "--silent", "robot_2:1.5", world_data=LATER_WORLD)
    result, rehearsal = record_of(out)
    assert rc == 0
    # The arena started once the twin listened: the twin heard the first running status.
    assert json.loads((out / "twin.json").read_text())["start_heard_s"] == 0.0
    assert result["success"] is False
    assert result["reason"] == "unresponsive: robot_2; no robot on goal 1"
    assert [r["responsive"] for r in result["robots"]] == [True, False]
    assert rehearsal["unresponsive"] == ["robot_2"]
    twin = json.loads((out / "twin.json").read_text())
    assert twin["radio"]["to_robot silent"] > 0
