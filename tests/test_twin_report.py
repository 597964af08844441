"""colcos-twin report: what rehearsal.json takes from the arena's result.json."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from colcos_arena import result
from colcos_twin import report
from engine_runs import engine_run_dir

TWIN = {"tracker_position_error_mm": {"n": 0}, "tracker_heading_error_deg": {"n": 0},
        "camera_frames": {"published": 3}, "camera_to_pose_latency_s": {"n": 0},
        "telemetry_to_command_latency_s": {"n": 0}}


def _run(tmp_path: Path) -> Path:
    run = engine_run_dir(tmp_path / "run", {"robots.count": 2}, 20.0, 3)
    (run / "twin.json").write_text(json.dumps(TWIN), encoding="utf-8")
    return run


def test_the_outcome_and_counts_are_the_records(tmp_path: Path) -> None:
    run = _run(tmp_path)
    written = json.loads((run / "result.json").read_text(encoding="utf-8"))
    composed = report.compose(run)
    assert {k: composed[k] for k in ("success", "reason", "finishing_time_s", "robots", "seed",
                                     "lost_events", "lost_at_end", "unresponsive")} == {
        "success": written["success"], "reason": written["reason"],
        "finishing_time_s": written["finishing_time_s"], "robots": 2, "seed": 3,
        "lost_events": 0, "lost_at_end": [], "unresponsive": []}
    assert composed["camera_frames"] == {"published": 3, "rate_hz": None,
                                         "skipped_while_rendering": 0, "stalls": 0}


def test_tracking_losses_and_unresponsive_robots_are_counted(tmp_path: Path) -> None:
    run = _run(tmp_path)
    record = result.load(run)
    lost = dataclasses.replace(record.robots[1], responsive=False)
    result.write(dataclasses.replace(
        record, robots=(record.robots[0], lost),
        tracking=result.Tracking(0.5, ("robot_2",), (
            result.TrackedRobot("robot_1", False, None, 1),
            result.TrackedRobot("robot_2", True, 10, 2)))), run)
    composed = report.compose(run)
    assert (composed["lost_events"], composed["lost_at_end"], composed["unresponsive"]) == (
        3, ["robot_2"], ["robot_2"])


def test_a_result_of_another_schema_is_refused_naming_the_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = _run(tmp_path)
    data = json.loads((run / "result.json").read_text(encoding="utf-8"))
    del data["seed"]
    (run / "result.json").write_text(json.dumps(data), encoding="utf-8")
    assert report.report_main([str(run), "--no-plot"]) == 2
    assert capsys.readouterr().err == (
        f"colcos-twin report: {str(run / 'result.json')!r} is not a result.json of this schema "
        "(docs/interfaces.md): missing or malformed 'seed'\n")
    assert not (run / report.REHEARSAL_FILE).exists()
