"""deploy.sh --video: the trial's video beside the run, with or without the figures."""

from __future__ import annotations

import cv2

from colcos_view import video
from colcos_view.run_source import load_run
from test_system_deployment import QUICK_WORLD, deploy, write_world


def test_no_plot_video_still_writes_a_decodable_trial_video(procs, tmp_path):
    out = tmp_path / "run"
    done, record = deploy(procs, out, "--config", str(write_world(tmp_path, QUICK_WORLD)),
                          "--robots", "2", "--seed", "3", "--no-plot", "--video")
    assert record["success"] is True
    assert f"wrote {out / 'trial.mp4'}" in done.stdout.splitlines()
    times = load_run(out).path.times
    expected = len(video.frame_times(float(times[0]), float(times[-1]), video.SPEEDUP,
                                     video.FPS))
    capture = cv2.VideoCapture(str(out / "trial.mp4"))
    frames = []
    while (frame := capture.read())[0]:
        frames.append(frame[1])
    assert expected > 0 and len(frames) == expected
    assert frames[0].shape[1] == video.WIDTH_PX
