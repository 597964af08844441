"""colcos-plot: figures of one run in the style of the paper's Fig. 4, Fig. 6b-d and Fig. 7.

    colcos-plot RUN_DIR [-o OUT_DIR] [--at SECONDS] [--video [--speedup X] [--fps F]]
    colcos-plot --bag BAG_DIR [--run RUN_DIR] [--robot I] [-o OUT_DIR] [--at SECONDS] [--video]

From a run directory's ``result.json`` and ``trajectory.csv`` (written by the arena) it
draws ``trajectories.png`` (every robot's path with heading arrows, goals, and the
half-width circle of each released repellent, as Fig. 7) and ``heatmap.png`` (the screen's
pheromone image at one moment with the robots and their four colour sensors, as Fig. 4).

From a bag (``colcos-bag record``, ``deploy.sh --record``) it draws the same two figures
with the paths from ``/robot_i/tracked_pose`` and the screen from the recorded
``/arena/pheromone_image``, and ``sensors_robot_I.png``: robot I's four colour-sensor
readings and its wheel commands over time (Fig. 6b-d). The world (arena, pheromones,
goals, release times) comes from the run's ``result.json`` (by default the bag's parent
directory, where deploy.sh puts it).

With ``--video`` it also writes ``trial.mp4``: the trial at ``--speedup`` times real time
(default 10) and ``--fps`` frames per second (default 30), drawn from the scene model
(``colcos_view.video``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from colcos_view import video
from colcos_view.bag_source import READ_ERRORS, add_source_arguments, load_source
from colcos_view.errors import VideoError
from colcos_view.run_figures import draw_heatmap, draw_sensor_traces, draw_trajectories

BAG_FIGURES = "bag-plots"  # default output folder of --bag, inside the run directory
VIDEO = "trial.mp4"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="colcos-plot", description=__doc__.splitlines()[0])
    add_source_arguments(parser, "draw from this bag instead (paths, screen images, one "
                         "robot's sensors and commands)",
                         "with --bag: whose sensor traces to draw (default 1)")
    parser.add_argument("-o", "--out", type=Path, help="where to write the PNGs (default: the "
                        f"run directory; with --bag: RUN_DIR/{BAG_FIGURES})")
    parser.add_argument("--at", type=float, help="heat map time in s (default: the end)")
    parser.add_argument("--video", action="store_true", help=f"also write {VIDEO}: the trial "
                        "as an MP4 (screen, goals, robots with trails, sensors and states)")
    parser.add_argument("--speedup", type=float, default=video.SPEEDUP, metavar="X",
                        help=f"with --video: sim seconds per video second (default "
                        f"{video.SPEEDUP:g})")
    parser.add_argument("--fps", type=float, default=video.FPS,
                        help=f"with --video: frames per second (default {video.FPS:g})")
    parser.add_argument("--video-width", type=int, default=video.WIDTH_PX, metavar="PX",
                        help=f"with --video: width in pixels (default {video.WIDTH_PX})")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        video.frame_times(0.0, 0.0, args.speedup, args.fps)
        video.video_size_check(args.video_width)
    except VideoError as err:
        parser.error(str(err))
    try:
        view, run = load_source(parser, args)
    except READ_ERRORS as err:
        print(f"colcos-plot: {err}", file=sys.stderr)
        return 2
    out = args.out or (args.run_dir if run is None
                       else (args.run or args.bag.absolute().parent) / BAG_FIGURES)
    out.mkdir(parents=True, exist_ok=True)
    written = [draw_trajectories(view, out), draw_heatmap(view, out, args.at)]
    if run is not None:
        written.append(draw_sensor_traces(run.trace, view.title, out))
    if args.video:
        try:
            video.write_video(view, out / VIDEO, args.speedup, args.fps, args.video_width,
                              video.print_progress(f"colcos-plot: {out / VIDEO}"))
        except VideoError as err:
            print(f"colcos-plot: --video: {err}", file=sys.stderr)
            return 2
        written.append(out / VIDEO)
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
