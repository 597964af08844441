"""Writing a trial's video (colcos-plot --video): seconds per minute of sim time, against
writing the same number of frames of one still image in the same run (the encoder alone).

    .venv/bin/python bench/bench_video.py               # the paper's world, seed 1
    .venv/bin/python bench/bench_video.py --seed 3 --robots 12

The trial comes from the batch engine (the run directory a deployment would leave), at the
defaults: 10x speed-up, 30 fps, 960 px wide. Results: bench/README.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from colcos_arena import result, trajectory
from colcos_experiments import engine
from colcos_interfaces_py import world
from colcos_view import video
from colcos_view.run_source import load_run


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--robots", type=int, default=6)
    args = parser.parse_args()
    cfg = world.load(None, {"robots.count": args.robots})
    run = engine.run(cfg, [args.seed], record=True)
    assert run.trajectory is not None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        result.write(result.trial_record(run.sim, 0), out)
        trajectory.write(trajectory.from_batch(run.trajectory, run.sim.release_step, cfg.dt),
                         out)
        view = load_run(out)
        sim_s = float(view.path.times[-1] - view.path.times[0])
        started = time.perf_counter()
        frames = video.write_video(view, out / "trial.mp4")
        took = time.perf_counter() - started
        size = video.video_size(view, video.WIDTH_PX)
        still = np.zeros((size[1], size[0], 3), np.uint8)
        writer = cv2.VideoWriter(str(out / "still.mp4"), cv2.VideoWriter.fourcc(*video.FOURCC),
                                 video.FPS, size)
        started = time.perf_counter()
        for _ in range(frames):
            writer.write(still)
        writer.release()
        encode = time.perf_counter() - started
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          f"N = {args.robots}, seed {args.seed}: {sim_s:.1f} s of sim time, {frames} frames "
          f"{size[0]}x{size[1]}")
    print(f"video: {took:.2f} s = {60 * took / sim_s:.2f} s per minute of sim time; "
          f"{took / encode:.1f}x the time to encode as many still frames ({encode:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
