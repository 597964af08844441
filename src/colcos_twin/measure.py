"""What a rehearsal measures (plain, no ROS): the tracker against the truth, latencies,
frame counts; summarised as percentiles for ``rehearsal.json``."""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

TRUTH_FILE = "truth.csv"  # beside the twin's report: the bodies' paths in trial time
TRUTH_COLUMNS = ("time_s", "robot", "x_m", "y_m", "heading_rad")
TRUTH_PERIOD_S = 0.2
KEPT_FRAMES = 200  # true poses kept per camera frame, by stamp, for matching tracked poses


def percentiles(values: list[float]) -> dict[str, float | int | None]:
    """``{"n", "p50", "p99", "max"}`` of ``values`` (None when there are none)."""
    if not values:
        return {"n": 0, "p50": None, "p99": None, "max": None}
    a = np.asarray(values, dtype=np.float64)
    return {"n": int(a.size), "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def heading_error_deg(a: float, b: float) -> float:
    """|a - b| in degrees, wrapped to [0, 180]."""
    return abs(math.degrees(math.remainder(a - b, math.tau)))


@dataclass
class Measurements:
    """Accumulated over a rehearsal; :meth:`report` is the twin's part of rehearsal.json."""

    robots: tuple[str, ...]
    truth: OrderedDict[int, np.ndarray] = field(default_factory=OrderedDict)  # stamp: [N, 3]
    rendered_at: dict[int, float] = field(default_factory=dict)  # stamp: wall s published
    render_s: list[float] = field(default_factory=list)  # exposure to publication, per frame
    position_mm: list[float] = field(default_factory=list)
    heading_deg: list[float] = field(default_factory=list)
    camera_to_pose_s: list[float] = field(default_factory=list)
    telemetry_to_command_s: list[float] = field(default_factory=list)
    frames_rendered: int = 0
    stamps: list[int] = field(default_factory=list)  # every rendered frame's stamp
    frames_tracked: set[int] = field(default_factory=set)  # stamps with a tracked pose
    unmatched_poses: int = 0  # tracked poses with a stamp of no kept frame

    def rendered(self, stamp_ns: int, poses: np.ndarray, wall_s: float,
                 exposed_s: float | None = None) -> None:
        """A camera frame stamped ``stamp_ns`` showing the bodies at ``poses`` went out at
        ``wall_s``, exposed at ``exposed_s`` (wall s; None: as it went out)."""
        self.frames_rendered += 1
        self.render_s.append(0.0 if exposed_s is None else wall_s - exposed_s)
        self.stamps.append(stamp_ns)
        self.truth[stamp_ns] = np.array(poses, dtype=np.float64)
        self.rendered_at[stamp_ns] = wall_s
        while len(self.truth) > KEPT_FRAMES:
            old, _ = self.truth.popitem(last=False)
            self.rendered_at.pop(old, None)

    def tracked(self, robot: str, stamp_ns: int, pose: tuple[float, float, float],
                wall_s: float) -> None:
        """The tracker's pose of ``robot`` for the frame stamped ``stamp_ns``, taken at
        ``wall_s``."""
        true = self.truth.get(stamp_ns)
        if true is None or robot not in self.robots:
            self.unmatched_poses += 1
            return
        x, y, heading = true[self.robots.index(robot)]
        self.position_mm.append(1000.0 * math.hypot(pose[0] - x, pose[1] - y))
        self.heading_deg.append(heading_error_deg(pose[2], heading))
        self.camera_to_pose_s.append(wall_s - self.rendered_at[stamp_ns])
        self.frames_tracked.add(stamp_ns)

    def report(self) -> dict[str, Any]:
        """The summary. Frames count from the first one the tracker saw (before it, the
        tracker was not running: calibration)."""
        first = min(self.frames_tracked, default=None)
        since = 0 if first is None else sum(s >= first for s in self.stamps)
        last = max(self.frames_tracked, default=None)
        span_s = 0.0 if first is None or last is None else (last - first) / 1e9
        # Frames tracked per second from the first tracked frame to the last one.
        tracked_per_s = (len(self.frames_tracked) - 1) / span_s if span_s > 0 else None
        return {
            "tracker_position_error_mm": percentiles(self.position_mm),
            "tracker_heading_error_deg": percentiles(self.heading_deg),
            "camera_to_pose_latency_s": percentiles(self.camera_to_pose_s),
            "camera_render_s": percentiles(self.render_s),
            "telemetry_to_command_latency_s": percentiles(self.telemetry_to_command_s),
            "camera_frames": {"rendered": self.frames_rendered,
                              "rendered_while_tracking": since,
                              "tracked": len(self.frames_tracked),
                              "dropped": since - len(self.frames_tracked),
                              "tracked_per_s": tracked_per_s},
            "unmatched_tracked_poses": self.unmatched_poses,
        }
