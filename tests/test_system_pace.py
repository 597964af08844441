"""deploy.sh --pace: lockstep no faster than X times real time, the same trial as without."""

from __future__ import annotations

import pytest

from support import BIN, ROOT
from test_arena_badinput import FAR_WORLD
from test_system_deployment import QUICK_WORLD, deploy, write_world

DEPLOY = str(ROOT / "scripts" / "deploy.sh")
PACE = 0.5  # the 1.8 s trial takes at least 3.6 s (about 0.2 s unpaced)


def test_a_paced_run_takes_its_sim_time_over_the_pace_and_is_the_same_trial(procs, tmp_path):
    world = write_world(tmp_path, QUICK_WORLD)
    common = ("--config", str(world), "--robots", "2", "--seed", "3", "--no-plot")
    done, paced = deploy(procs, tmp_path / "paced", *common, "--pace", f"{PACE:g}")
    _, fast = deploy(procs, tmp_path / "fast", *common)
    assert paced["success"] is True and paced["timing"] == "lockstep"
    assert f"lockstep at most {PACE:g}x real time" in done.stdout
    # Step k starts no sooner than t_k / pace after the start, the last one too.
    assert paced["sim_time_s"] >= 1.0
    assert paced["wall_time_s"] >= paced["sim_time_s"] / PACE
    assert paced["real_time_factor"] <= PACE
    assert paced["sim_time_s"] == fast["sim_time_s"]
    assert ((tmp_path / "paced" / "trajectory.csv").read_bytes()
            == (tmp_path / "fast" / "trajectory.csv").read_bytes())


def test_a_pace_slower_than_the_robots_hold_time_rejects_no_command(procs, tmp_path):
    # 2.5 s of wall time per step: each robot, without a reading for hold_after_s (2 s),
    # sends its hold-still command between steps; the arena awaits nothing then.
    world = write_world(tmp_path, {**FAR_WORLD, "trial": {"t_out_s": 0.4}})
    common = ("--config", str(world), "--no-plot")
    _, paced = deploy(procs, tmp_path / "paced", *common, "--pace", "0.08")
    _, fast = deploy(procs, tmp_path / "fast", *common)
    assert "holding still" in (tmp_path / "paced" / "logs" / "robot_1.log").read_text()
    assert paced["rejected_messages"] == {} and paced["late_commands"] == 0
    assert paced["wall_time_s"] >= 0.4 / 0.08
    assert ((tmp_path / "paced" / "trajectory.csv").read_bytes()
            == (tmp_path / "fast" / "trajectory.csv").read_bytes())


@pytest.mark.parametrize(("args", "message"), [
    (["--pace", "0"], "deploy.sh: --pace '0': expected a number > 0 and <= 1000 (times real "
                      "time)"),
    (["--pace", "-1"], "deploy.sh: --pace '-1': expected a number > 0 and <= 1000 (times "
                       "real time)"),
    (["--pace", "x"], "deploy.sh: --pace 'x': expected a number > 0 and <= 1000 (times real "
                      "time)"),
    (["--pace", "1", "--timing", "realtime"], "deploy.sh: --pace '1': expected lockstep "
     "timing; the trial's timing is realtime, which runs at real time already"),
])
def test_a_bad_pace_exits_2_saying_what_was_expected(procs, tmp_path, args, message):
    out = tmp_path / "run"
    done = procs.run([DEPLOY, "--robots", "2", "--out", str(out), *args], 60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr.splitlines(), done.stderr
    assert not out.exists()


@pytest.mark.parametrize(("args", "message"), [
    (["--pace", "-1"], "colcos-arena: pace -1.0: expected a number >= 0 and <= 1000 (times "
                       "real time; 0: as fast as the robots answer)"),
    (["--pace", "1", "--set", "trial.timing=realtime"], "colcos-arena: pace 1.0: expected "
     "lockstep timing; timing realtime runs at real time already"),
    (["--ros-args", "-p", "pace:=2.0", "-p", "timing:=realtime"], "colcos-arena: pace 2.0: "
     "expected lockstep timing; timing realtime runs at real time already"),
    (["--ros-args", "-p", "pace:=5000.0"], "colcos-arena: parameter pace: Invalid parameter "
     "value (5000.0) for parameter. Reason: Parameter pace out of range Min: 0.0, Max: "
     "1000.0, value: 5000.0: pace"),
])
def test_the_arena_refuses_a_pace_it_cannot_keep(procs, tmp_path, args, message):
    done = procs.run([str(BIN / "colcos-arena"), "--out", str(tmp_path / "run"), *args], 60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr.splitlines(), done.stderr
    assert not (tmp_path / "run" / "result.json").exists()
