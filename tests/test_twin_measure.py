"""What a rehearsal measures (colcos_twin.measure): tracked poses against the truth of their
frame, latencies, frame counts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_twin.measure import KEPT_FRAMES, Measurements, heading_error_deg, percentiles

MS = 1_000_000  # ns


def test_percentiles_of_none_and_of_values() -> None:
    assert percentiles([]) == {"n": 0, "p50": None, "p99": None, "max": None}
    assert percentiles([3.0]) == {"n": 1, "p50": 3.0, "p99": 3.0, "max": 3.0}
    stats = percentiles([float(v) for v in range(101)])  # 0 .. 100
    assert stats == {"n": 101, "p50": 50.0, "p99": 99.0, "max": 100.0}


@pytest.mark.parametrize(("a", "b", "deg"), [(0.0, 0.0, 0.0), (0.1, -0.1, 11.459155902616466),
                                             (math.pi - 0.01, -math.pi + 0.01,
                                              1.1459155902616533), (0.0, math.pi, 180.0)])
def test_heading_error_wraps_to_0_180(a: float, b: float, deg: float) -> None:
    assert heading_error_deg(a, b) == pytest.approx(deg, abs=1e-12)


def test_tracked_poses_are_matched_to_their_frame_by_stamp() -> None:
    m = Measurements(("robot_1", "robot_2"))
    truth = np.array([[0.5, 0.4, 0.0], [1.0, 0.2, 3.0]])
    m.rendered(100 * MS, truth, wall_s=10.0, exposed_s=9.93)
    m.rendered(200 * MS, truth + [0.01, 0.0, 0.0], wall_s=10.1, exposed_s=10.02)
    m.rendered(300 * MS, truth, wall_s=10.2)  # never tracked: dropped
    m.tracked("robot_1", 100 * MS, (0.503, 0.404, 0.01), wall_s=10.025)
    m.tracked("robot_2", 200 * MS, (1.01, 0.2, 3.0), wall_s=10.150)
    m.tracked("robot_2", 999 * MS, (1.0, 0.2, 3.0), wall_s=10.3)  # no such frame
    m.tracked("robot_9", 100 * MS, (0.5, 0.4, 0.0), wall_s=10.3)  # no such robot
    report = m.report()
    assert report["tracker_position_error_mm"]["n"] == 2
    assert report["tracker_position_error_mm"]["max"] == pytest.approx(5.0)  # 3-4-5 mm
    assert report["tracker_heading_error_deg"]["max"] == pytest.approx(math.degrees(0.01))
    latency = report["camera_to_pose_latency_s"]
    assert latency["n"] == 2 and latency["max"] == pytest.approx(0.050)
    assert latency["p50"] == pytest.approx(0.0375)
    render = report["camera_render_s"]
    assert render["n"] == 3 and render["max"] == pytest.approx(0.08)
    assert sorted([0.0, 0.07, 0.08]) == pytest.approx(sorted(m.render_s))
    assert report["unmatched_tracked_poses"] == 2
    frames = report["camera_frames"]
    assert {k: frames[k] for k in ("rendered", "rendered_while_tracking", "tracked",
                                   "dropped")} == {"rendered": 3, "rendered_while_tracking": 3,
                                                   "tracked": 2, "dropped": 1}
    assert frames["tracked_per_s"] == pytest.approx(10.0)  # 2 frames 0.1 s apart


def test_frames_before_the_first_tracked_one_are_not_dropped_ones() -> None:
    m = Measurements(("robot_1",))
    pose = np.array([[0.5, 0.4, 0.0]])
    for k in range(5):  # the tracker starts with the fourth frame
        m.rendered(k * 100 * MS, pose, wall_s=k * 0.1)
    m.tracked("robot_1", 300 * MS, (0.5, 0.4, 0.0), wall_s=0.32)
    frames = m.report()["camera_frames"]
    assert (frames["rendered"], frames["rendered_while_tracking"], frames["tracked"],
            frames["dropped"], frames["tracked_per_s"]) == (5, 2, 1, 1, None)
    assert Measurements(("robot_1",)).report()["camera_frames"] == {
        "rendered": 0, "rendered_while_tracking": 0, "tracked": 0, "dropped": 0,
        "tracked_per_s": None}


def test_only_the_latest_frames_are_kept_for_matching() -> None:
    m = Measurements(("robot_1",))
    pose = np.array([[0.5, 0.4, 0.0]])
    for k in range(KEPT_FRAMES + 1):
        m.rendered(k * MS, pose, wall_s=float(k))
    assert len(m.truth) == len(m.rendered_at) == KEPT_FRAMES
    m.tracked("robot_1", 0, (0.5, 0.4, 0.0), wall_s=0.0)  # the oldest frame is gone
    m.tracked("robot_1", KEPT_FRAMES * MS, (0.5, 0.4, 0.0), wall_s=KEPT_FRAMES + 0.02)
    assert (m.unmatched_poses, len(m.position_mm)) == (1, 1)
