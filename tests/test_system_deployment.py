"""Multi-process tests: the arena and robot processes over ROS 2 (loopback-only, own domain)."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.release import Refusal
from colcos_experiments import engine
from colcos_arena import result
from support import BIN, ROOT, Processes
from rosprobe import FakeRobot

# Two robots 8 cm from their goals, facing them: a trial of a few seconds of sim time.
QUICK_WORLD = {
    "robots": {"count": 2, "poses": [[0.525, 0.40, 0.0], [0.905, 0.40, 3.14159]]},
    "goals": {"grid": [2, 1]},
    "trial": {"t_out_s": 60.0},
}


def write_world(tmp_path: Path, world: dict, name: str = "world.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(world), encoding="utf-8")
    return path


def deploy(procs: Processes, out: Path, *args: str, timeout: float = 120.0
           ) -> tuple[subprocess.CompletedProcess[str], dict]:
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--out", str(out), *args], timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    return done, json.loads((out / "result.json").read_text())


def wait_for_line(path: Path, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return
        time.sleep(0.05)
    raise AssertionError(f"{text!r} not in {path} after {timeout} s:\n"
                         + (path.read_text(errors="replace") if path.exists() else ""))


def test_two_robot_lockstep_succeeds_and_equals_the_batch_engine(procs, tmp_path):
    done, record = deploy(procs, tmp_path / "run", "--robots", "2", "--seed", "1")
    assert record["success"] is True
    assert record["timing"] == "lockstep"
    assert [r["state"] for r in record["robots"]] == ["released", "released"]
    assert sorted(r["goal"] for r in record["robots"]) == [0, 1]
    assert "SUCCESS" in done.stdout and "run directory" in done.stdout
    assert (tmp_path / "run" / "logs" / "robot_2.log").exists()
    # The same trial in the batch engine, same functions: the same record, bit for bit.
    cfg = world_config.load(None, {"robots.count": 2, "trial.seed": 1})
    batch = result.trial_record(engine.run(cfg, [1]).sim, 0).to_json()
    assert result.reproducible_part(batch) == {
        k: v for k, v in result.reproducible_part(record).items() if k in batch}


@pytest.mark.parametrize(("robots", "seed"), [(6, 3), (3, 5)])  # odd N too
def test_lockstep_ros_run_equals_the_batch_engine(procs, tmp_path, robots, seed):
    world = write_world(tmp_path, {"robots": {"count": robots}, "trial": {"t_out_s": 60.0}})
    _, record = deploy(procs, tmp_path / "run", "--config", str(world), "--seed", str(seed))
    cfg = world_config.load(world, {"trial.seed": seed})
    batch = result.trial_record(engine.run(cfg, [seed]).sim, 0).to_json()
    ros = result.reproducible_part(record)
    assert set(batch) <= set(ros)
    for key in batch:
        assert ros[key] == batch[key], key  # positions equal to the last bit, not just 1e-9 m
    assert any(r["stop_time_s"] is not None for r in record["robots"])


def test_evolving_species_in_the_ros_run_equal_the_batch_engine(procs, tmp_path):
    # An evaporating, diffusing repellent and a green species from points, one of
    # them emitting from t = 3 s: the arena evolves the field with /clock's time, as the engine.
    world = write_world(tmp_path, {
        "robots": {"count": 4}, "trial": {"t_out_s": 40.0, "image_period_s": 0.5},
        "repellent": {"half_life_s": 20.0, "diffusion_m2_s": 1.0e-5},
        "species": [{"name": "patch", "channel": "green", "emission": "continuous",
                     "diffusion_m2_s": 2.0e-5, "peak": 0.05,
                     "points": [[0.4, 0.4, 0.0], [1.0, 0.3, 3.0]]}]})
    _, record = deploy(procs, tmp_path / "run", "--config", str(world), "--seed", "2")
    cfg = world_config.load(world, {"trial.seed": 2})
    batch = result.trial_record(engine.run(cfg, [2]).sim, 0).to_json()
    ros = result.reproducible_part(record)
    for key in batch:
        assert ros[key] == batch[key], key
    assert record["pheromones"]["species"][0]["name"] == "patch"
    assert any(r["stop_time_s"] is not None for r in record["robots"])


def test_the_seed_of_the_config_file_is_the_trials(procs, tmp_path):
    # deploy.sh must not override it (run after run, the same seed gives the same trial:
    # tests/test_system_determinism.py).
    world = write_world(tmp_path, {**QUICK_WORLD, "trial": {"t_out_s": 60.0, "seed": 4}})
    _, record = deploy(procs, tmp_path / "run", "--config", str(world), "--no-plot")
    assert record["seed"] == 4
    cfg = world_config.load(world)
    batch = result.trial_record(engine.run(cfg, [4]).sim, 0).to_json()
    assert result.reproducible_part(batch) == {
        k: v for k, v in result.reproducible_part(record).items() if k in batch}


def test_realtime_run_completes(procs, tmp_path):
    world = write_world(tmp_path, QUICK_WORLD)
    _, record = deploy(procs, tmp_path / "run", "--config", str(world), "--timing", "realtime")
    assert record["timing"] == "realtime"
    assert record["success"] is True, record["reason"]
    assert all(r["released"] for r in record["robots"])
    # Real time: the trial's sim time took about as long on the wall clock.
    assert record["wall_time_s"] >= 0.8 * record["sim_time_s"]


def test_realtime_detects_a_killed_robot(procs, tmp_path):
    world = write_world(tmp_path, {**QUICK_WORLD, "trial": {
        "t_out_s": 60.0, "timing": "realtime", "response_timeout_s": 1.0}})
    out = tmp_path / "run"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(out)])
    robots = [procs.start(f"robot_{i}", [str(BIN / "colcos-robot"), "--config", str(world),
                                         "--ros-args", "-r", f"__ns:=/robot_{i}"])
              for i in (1, 2)]
    wait_for_line(arena.log_path, "trial starts", 60.0)
    robots[1].send_signal(signal.SIGKILL)
    assert arena.wait(timeout=60) == 0, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    assert record["timing"] == "realtime"
    assert [r["state"] for r in record["robots"]] == ["released", "unresponsive"]
    assert record["sim_time_s"] < 30.0  # ended when robot_1 was done, not at T_out


def test_release_service_rejects_a_moving_robot_with_its_reason(procs, tmp_path, ros_env):
    world = write_world(tmp_path, {**QUICK_WORLD, "robots": {
        "count": 2, "poses": [[0.2, 0.2, 0.0], [0.2, 0.6, 0.0]]},
        "goals": {"positions": [[1.0, 0.4], [1.2, 0.4]]}})
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(tmp_path / "run")])
    robot = FakeRobot("robot_1", int(ros_env["ROS_DOMAIN_ID"]), others=("robot_2",))
    try:
        robot.command = (2.0, 2.0)
        assert robot.spin_until(lambda: len(robot.stamps) >= 3, 30.0), arena.log_path.read_text()
        moving = robot.release()
        assert (moving.success, moving.message) == (False, Refusal.MOVING.value)
        robot.command = (0.0, 0.0)
        seen = len(robot.stamps)
        assert robot.spin_until(lambda: len(robot.stamps) >= seen + 2, 10.0)
        first = robot.release()
        assert (first.success, first.message) == (True, "released")
        again = robot.release()
        assert (again.success, again.message) == (False, Refusal.ALREADY_RELEASED.value)
    finally:
        robot.close()


def start_two_robots(procs: Processes, tmp_path: Path, robot_2_args: tuple[str, ...] = ()
                     ) -> tuple[subprocess.Popen, list[subprocess.Popen], Path]:
    """Arena and two robot processes (seed 2, T_out 300 s, response timeout 1 s), started
    by hand; returns once the trial has started: (arena, robots, run directory)."""
    world = write_world(tmp_path, {"robots": {"count": 2}, "goals": {"grid": [2, 1]},
                                   "trial": {"t_out_s": 300.0, "response_timeout_s": 1.0,
                                             "seed": 2}})
    out = tmp_path / "run"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(out)])
    robots = [procs.start(f"robot_{i}", [str(BIN / "colcos-robot"), "--config", str(world),
                                         "--ros-args", "-r", f"__ns:=/robot_{i}",
                                         "-p", "seed:=2", *(robot_2_args if i == 2 else ())])
              for i in (1, 2)]
    wait_for_line(arena.log_path, "trial starts", 60.0)
    return arena, robots, out


def test_robot_killed_mid_trial_is_reported_unresponsive(procs, tmp_path):
    arena, robots, out = start_two_robots(procs, tmp_path)
    time.sleep(0.3)
    robots[1].send_signal(signal.SIGKILL)
    assert arena.wait(timeout=120) == 0, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    lost = record["robots"][1]
    assert (lost["name"], lost["state"], lost["responsive"]) == ("robot_2", "unresponsive",
                                                                 False)
    assert lost["lost_time_s"] is not None and lost["lost_time_s"] < record["t_out_s"]
    assert record["robots"][0]["responsive"] is True
    assert record["success"] is False
    assert "unresponsive: robot_2" in record["reason"]
    assert "marked unresponsive" in arena.log_path.read_text()


def test_bad_config_exits_2_naming_the_key(procs, tmp_path):
    world = write_world(tmp_path, {"trial": {"t_out": 10}})
    done = procs.run([str(BIN / "colcos-arena"), "--config", str(world)], 30)
    assert done.returncode == 2
    assert "unknown key world.trial.t_out" in done.stderr and "t_out_s" in done.stderr
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--config", str(world),
                      "--out", str(tmp_path / "x")], 30)
    assert done.returncode == 2
    assert not (tmp_path / "x").exists()


def test_out_of_range_ros_parameter_exits_2(procs, tmp_path):
    done = procs.run([str(BIN / "colcos-arena"), "--out", str(tmp_path),
                      "--ros-args", "-p", "robots:=0"], 30)
    assert done.returncode == 2, done.stderr
    assert "robots" in done.stderr


def test_deploy_sigterm_stops_every_process_and_records_the_interruption(procs, tmp_path):
    out = tmp_path / "run"
    deploy_proc = procs.start("deploy", [str(ROOT / "scripts" / "deploy.sh"), "--out",
                                         str(out), "--robots", "4", "--seed", "3"])
    wait_for_line(out / "logs" / "arena.log", "trial starts", 60.0)
    time.sleep(0.5)
    sent = time.monotonic()
    deploy_proc.send_signal(signal.SIGTERM)
    assert deploy_proc.wait(timeout=10) == 143
    assert time.monotonic() - sent < 5.0
    survivors = subprocess.run(["pgrep", "-s", str(deploy_proc.pid)], capture_output=True,
                               text=True).stdout.split()
    assert survivors == []
    record = json.loads((out / "result.json").read_text())
    assert record["interrupted"] is True and record["success"] is False
    assert record["reason"] == "interrupted before the trial ended"


def test_an_arena_interrupted_in_start_up_records_it(procs, tmp_path):
    out = tmp_path / "run"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--out", str(out), "--set",
                                  "robots.count=3"])
    wait_for_line(arena.log_path, "waiting for robots", 30.0)
    time.sleep(0.5)  # spinning in its barrier (a signal while the node is built is a case too)
    arena.send_signal(signal.SIGTERM)
    assert arena.wait(timeout=10) == 130, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    assert (record["success"], record["interrupted"], record["phase"], record["failure"],
            record["reason"], record.get("robots_present", []), record["sim_time_s"]) == (
        False, True, "start-up", "interrupted",
        "interrupted during start-up, before the trial began", [], 0.0)
    assert len(record["robots"]) == 3


@pytest.mark.parametrize("record_flag", [[], ["--record"]])
def test_deploy_interrupted_at_launch_leaves_a_result(procs, tmp_path, record_flag):
    out = tmp_path / "run"
    deploy_proc = subprocess.Popen(
        [str(ROOT / "scripts" / "deploy.sh"), "--out", str(out), "--robots", "2", "--no-plot",
         *record_flag], env=procs.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True)
    assert deploy_proc.stdout is not None
    for line in deploy_proc.stdout:  # the run directory exists; the arena may not yet
        if line.startswith("deploy: arena + 2 robots"):
            break
    deploy_proc.send_signal(signal.SIGTERM)
    _, err = deploy_proc.communicate(timeout=30)
    assert deploy_proc.returncode == 143, err
    record = json.loads((out / "result.json").read_text())
    assert (record["success"], record["interrupted"], record["failure"]) == (
        False, True, "interrupted")
    assert record["phase"] in ("launch", "start-up", "trial")
    if record_flag and (out / "bag").exists():  # the bag, if begun, is closed and readable
        info = subprocess.run([str(BIN / "colcos-bag"), "info", str(out / "bag")],
                              capture_output=True, text=True)
        assert info.returncode == 0, info.stderr


def test_params_file_sets_knobs_and_startup_barrier_names_missing_robots(procs, tmp_path):
    params = tmp_path / "arena.yaml"
    params.write_text(yaml.safe_dump({"arena": {"ros__parameters": {
        "robots": 4, "startup_timeout_s": 0.5, "seed": 9}}}))
    done = procs.run([str(BIN / "colcos-arena"), "--out", str(tmp_path), "--ros-args",
                      "--params-file", str(params)], 30)
    assert done.returncode == 1, done.stderr
    assert "4 robots, seed 9" in done.stderr
    assert "missing robots robot_1, robot_2, robot_3, robot_4" in done.stderr
    record = json.loads((tmp_path / "result.json").read_text())  # it says what happened
    assert (record["success"], record["interrupted"], record["phase"], record["failure"]) == (
        False, False, "start-up", "start-up")
    assert record["reason"].startswith("start-up timeout after 0.5 s: missing robots robot_1, "
                                       "robot_2, robot_3, robot_4")
    assert (record["robots_present"], record["sim_time_s"]) == ([], 0.0)
