"""colcos-sweep: statistics, specs, reproducibility, and the CLI end to end."""

from __future__ import annotations

import csv
import json

import pytest

from colcos_interfaces_py import world as world_config
from colcos_experiments import cli, figures
from colcos_experiments.errors import SweepError
from colcos_experiments.experiments import custom_points, paper_points
from colcos_experiments.stats import finishing_times, summarise, wilson
from colcos_experiments.sweep import Outcome, TrialLog, TrialRow, read_rows, run_points
from colcos_interfaces_py.seeding import trial_seeds


def test_wilson_interval_known_values():
    lo, hi = wilson(8, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)
    assert wilson(0, 10)[0] == 0.0 and round(wilson(0, 10)[1], 4) == 0.2775
    assert wilson(10, 10)[1] == 1.0 and round(wilson(10, 10)[0], 4) == 0.7225
    for n in (1, 7, 100, 1200):  # exact at the edges (the formula alone leaves ~1e-18)
        assert (wilson(0, n)[0], wilson(n, n)[1]) == (0.0, 1.0)
    with pytest.raises(ValueError, match="successes 11 must be within 0..10"):
        wilson(11, 10)


def test_summary_of_a_hand_made_table():
    rows = [Outcome(0, True, t, "", "") for t in (10.0, 20.0, 60.0)]
    rows += [Outcome(0, False, None, f, "") for f in ("time-out", "time-out", "crowded")]
    s = summarise(rows)
    assert (s["trials"], s["successes"], s["success_rate"]) == (6, 3, 0.5)
    assert s["t_f"] == {"n": 3, "mean": 30.0, "median": 20.0, "std": pytest.approx(26.457513),
                        "below_mean": pytest.approx(2 / 3)}
    assert s["failures"] == {"crowded": 1, "time-out": 2}
    assert finishing_times([])["mean"] is None


def test_paper_points_match_the_paper():
    base = world_config.load(None)
    sizes = paper_points("swarm-size", base)
    assert [p.params["robots"] for p in sizes] == [2, 4, 6, 8, 10, 12]
    assert all(p.config.attractive.sigma_x_m == 0.06 and p.config.repellent.sigma_y_m == 0.075
               for p in sizes)
    diffusion = paper_points("diffusion", base)
    assert [(p.config.attractive.sigma_x_m, p.config.repellent.sigma_x_m) for p in diffusion] \
        == [(0.05, 0.065), (0.06, 0.075), (0.07, 0.085), (0.08, 0.095)]
    ablation = paper_points("ablation", base)
    assert [(p.config.repellent.enabled, p.config.controller.release) for p in ablation] == [
        (True, True), (False, False)]
    assert len(paper_points("paper", base)) == 12


@pytest.mark.parametrize(("spec", "message"), [
    ("grid: {robots.cout: [2]}", "unknown key world.robots.cout"),
    ("grid: {robots.count: []}", "grid.robots.count = []: expected a non-empty list"),
    ("grid: {robots.count: [8], goals.grid: [[3, 2]]}",
     "robots.count = 8 is larger than the 6 goals"),
    ("grid: {trial.t_out_s: [-1]}", "world.trial.t_out_s = -1.0: expected > 0.0"),
    ("grids: {robots.count: [2]}", "sweep spec key 'grids' is unknown"),
    ("base: 3\ngrid: {robots.count: [2]}", "sweep spec base = 3: expected a mapping"),
])
def test_bad_sweep_specs_are_rejected_with_the_reason(tmp_path, spec, message):
    path = tmp_path / "spec.yaml"
    path.write_text(spec)
    with pytest.raises(SweepError, match=None) as info:
        custom_points(path, world_config.load(None))
    assert message in str(info.value)


def test_same_seed_gives_the_same_rows(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: {trial.t_out_s: 40}\ngrid: {robots.count: [2, 4]}\n")
    points = custom_points(spec, world_config.load(None))
    one = run_points(points, 3, 7, 1, "batch", tmp_path)
    two = run_points(points, 3, 7, 2, "batch", tmp_path)
    assert one == two
    seeds = trial_seeds(7, 3)
    assert [(r.params["robots.count"], r.seed) for r in one] == [
        (2, seeds[0]), (2, seeds[1]), (2, seeds[2]), (4, seeds[0]), (4, seeds[1]), (4, seeds[2])]


def run_custom(tmp_path, name: str, spec_text: str, trials: int):
    """``colcos-sweep custom`` (one worker) on a spec written to ``tmp_path``; its --out."""
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(spec_text)
    out = tmp_path / f"out-{name}"
    assert cli.main(["custom", "--spec", str(spec), "--trials", str(trials), "--out",
                     str(out), "--workers", "1"]) == 0
    return out


def test_cli_tiny_sweep_end_to_end(tmp_path, capsys):
    out = run_custom(tmp_path, "tiny", "name: tiny\nbase: {trial.t_out_s: 60}\n"
                     "grid: {robots.count: [2], repellent.enabled: [true, false]}\n", 3)
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert [r["seed"] for r in rows] == [str(s) for s in trial_seeds(1, 3)] * 2
    assert list(rows[0]) == ["experiment", "robots.count", "repellent.enabled", "seed",
                             "success", "finishing_time_s", "failure", "reason"]
    summary = json.loads((out / "summary.json").read_text())
    assert [p["params"] for p in summary["points"]] == [
        {"robots.count": 2, "repellent.enabled": True},
        {"robots.count": 2, "repellent.enabled": False}]
    for point, mine in zip(summary["points"], (rows[:3], rows[3:])):
        assert point["successes"] == sum(r["success"] == "True" for r in mine)
    assert "S_r" in capsys.readouterr().out


def test_cli_draws_the_paper_figures(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["ablation", "--trials", "2", "--out", str(out), "--workers", "2"]) == 0
    png = out / "figures" / "ablation.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_custom_sweep_of_one_key_gets_its_figure(tmp_path):
    # docs/pheromones.md's example is such a sweep: S_r and T_f against the key's values, in order.
    out = run_custom(tmp_path, "evap", "name: evap\nbase: {robots.count: 2, trial.t_out_s: 60}\n"
                     "grid: {repellent.half_life_s: [null, 30.0]}\n", 2)
    assert (out / "figures" / "evap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert [r["repellent.half_life_s"] for r in rows] == ["", "", "30.0", "30.0"]
    assert [figures._label(v) for v in (None, 30.0, 2, True)] == ["none", "30", "2", "True"]
    # Two keys: no figure drawn (which axis?), the tables only.
    two = run_custom(tmp_path, "two", "name: two\nbase: {trial.t_out_s: 40}\n"
                     "grid: {robots.count: [2], repellent.half_life_s: [30.0]}\n", 1)
    assert (two / "trials.csv").exists() and not (two / "figures" / "two.png").exists()


def test_cli_rejects_bad_options(tmp_path, capsys):
    assert cli.main(["ablation", "--trials", "0"]) == 2
    assert "--trials 0: expected >= 1" in capsys.readouterr().err
    assert cli.main(["custom"]) == 2
    assert "custom needs --spec FILE" in capsys.readouterr().err


def _rows(experiment: str, key: str, value: object, successes: int, trials: int
          ) -> list[TrialRow]:
    return [TrialRow(experiment, {key: value}, k, k < successes,
                     30.0 + k if k < successes else None,
                     "" if k < successes else "time-out", "") for k in range(trials)]


@pytest.mark.parametrize("counts", [
    [(0, 100), (100, 100)],  # no success at one point, all at the other
    [(0, 1), (0, 1)],  # one trial a point, no T_f anywhere
    [(1, 1)],  # a single point of a single trial
])
def test_figures_are_drawn_for_every_outcome(tmp_path, counts):
    summary = {"points": []}
    rows: list[TrialRow] = []
    for i, (k, n) in enumerate(counts):
        for experiment, key, value in (("swarm-size", "robots", 2 * i + 2),
                                       ("diffusion", "sigma_a_m", 0.05 + 0.01 * i),
                                       ("ablation", "repellent", i == 0),
                                       ("custom", "trial.seed", i)):
            mine = _rows(experiment, key, value, k, n)
            rows += mine
            summary["points"].append({"experiment": experiment, "params": {key: value},
                                      **summarise(mine)})
    written = figures.draw(summary["points"], rows, tmp_path)
    assert sorted(p.name for p in written) == ["ablation.png", "custom.png", "diffusion.png",
                                               "swarm-size.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in written)


def test_different_base_seeds_give_independent_trials_and_points_share_them():
    one, five = trial_seeds(1, 100), trial_seeds(5, 100)
    assert len(set(one)) == 100 and not set(one) & set(five)  # no trial shared
    assert trial_seeds(5, 3) == five[:3]  # a longer sweep extends a shorter one
    assert all(0 <= s < 2 ** 32 for s in one + five)
    assert trial_seeds(0, 0) == []
    with pytest.raises(ValueError, match="base seed -1 must be >= 0"):
        trial_seeds(-1, 3)


def test_a_trials_seed_reruns_that_trial_alone(tmp_path):
    from colcos_experiments import engine

    spec = tmp_path / "spec.yaml"
    spec.write_text("base: {trial.t_out_s: 60}\ngrid: {robots.count: [3]}\n")
    points = custom_points(spec, world_config.load(None))
    rows = run_points(points, 4, 11, 1, "batch", tmp_path)  # base seed 11: no other test's
    for row in rows:
        config = world_config.load(None, {"robots.count": 3, "trial.t_out_s": 60.0,
                                          "trial.seed": row.seed})
        sim = engine.run(config, [config.trial.seed]).sim
        assert (bool(sim.success[0]), sim.verdict(0).reason) == (row.success, row.reason)


def test_a_resumed_sweep_runs_only_the_missing_trials_and_equals_a_whole_one(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: {trial.t_out_s: 40}\ngrid: {robots.count: [2, 3]}\n")
    points = custom_points(spec, world_config.load(None))
    whole = run_points(points, 4, 13, 1, "batch", tmp_path)
    done = [r for r in whole if r.params["robots.count"] == 3] + whole[:1]  # a world and one trial
    ran: list[int] = []
    resumed = run_points(points, 4, 13, 1, "batch", tmp_path, ran.append, done_rows=done)
    assert resumed == whole and sum(ran) == len(whole) - len(done)
    assert run_points(points, 4, 13, 1, "batch", tmp_path, ran.append, done_rows=whole) == whole
    assert sum(ran) == len(whole) - len(done)  # nothing left to run


def test_an_interrupted_sweep_keeps_its_trials_and_resume_finishes_it(tmp_path):
    import signal
    import subprocess
    import time

    from support import BIN

    spec = tmp_path / "spec.yaml"
    spec.write_text("name: resume\nbase: {trial.t_out_s: 300}\n"
                    "grid: {robots.count: [4, 6, 8]}\n")
    sweep = [str(BIN / "colcos-sweep"), "custom", "--spec", str(spec), "--trials", "3",
             "--seed", "17", "--workers", "1", "--no-figures"]
    whole = tmp_path / "whole"
    assert subprocess.run([*sweep, "--out", str(whole)], capture_output=True).returncode == 0
    cut = tmp_path / "cut"
    proc = subprocess.Popen([*sweep, "--out", str(cut)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    lines = cut / "trials.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and not (
            lines.exists() and len(lines.read_text().splitlines()) >= 4):  # header + a world
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    kept = lines.read_text().splitlines()
    assert 4 <= len(kept) < 10 and f"colcos-sweep --resume {cut} runs the rest" in err
    assert set(kept[1:]) <= set((whole / "trials.csv").read_text().splitlines()[1:])
    again = subprocess.run([str(BIN / "colcos-sweep"), "--resume", str(cut), "--workers", "1",
                            "--no-figures"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert f"(resumed: {len(kept) - 1} trials done)" in again.stderr
    assert lines.read_bytes() == (whole / "trials.csv").read_bytes()
    assert json.loads((cut / "summary.json").read_text())["points"] == \
        json.loads((whole / "summary.json").read_text())["points"]


def test_an_interrupted_sweep_stops_its_workers_at_once(tmp_path):
    import signal
    import subprocess
    import time
    from pathlib import Path

    from sockets import descendants
    from support import BIN

    spec = tmp_path / "spec.yaml"  # without repellent nearly every trial runs to T_out
    spec.write_text("name: stop\nbase: {repellent.enabled: false, robots.count: 6}\n"
                    "grid: {trial.t_out_s: [60, 900, 901]}\n")
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BIN / "colcos-sweep"), "custom", "--spec", str(spec),
                             "--trials", "100", "--seed", "23", "--workers", "2",
                             "--no-figures", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    lines = out / "trials.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and not (
            lines.exists() and len(lines.read_text().splitlines()) >= 101):  # the 60 s world
        time.sleep(0.05)
    workers = descendants(proc.pid) - {proc.pid}
    assert len(workers) == 2  # each with a batch of 100 trials of 900 s (4,500 steps) to go
    signalled = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    stopped_in = time.monotonic() - signalled
    assert proc.returncode == 130, err
    assert len(lines.read_text().splitlines()) == 101  # the long batches were cut short
    assert [pid for pid in workers if Path(f"/proc/{pid}").exists()] == []
    assert stopped_in < 10  # terminated, not waited for (a batch takes minutes here)


def test_resume_refuses_settings_and_a_directory_without_a_sweep(tmp_path, capsys):
    assert cli.main(["paper", "--resume", str(tmp_path)]) == 2
    assert "takes the sweep's settings from sweep.json; give none of them (got: an " \
        "experiment)" in capsys.readouterr().err
    assert cli.main(["--resume", str(tmp_path)]) == 2
    assert "expected the output directory of a colcos-sweep run" in capsys.readouterr().err
    assert cli.main([]) == 2
    assert "expected an experiment (or --resume DIR)" in capsys.readouterr().err


# Lines of the seed-1 paper sweep's trials.csv, as colcos-sweep writes it.
PAPER_CSV = '''\
experiment,repellent,robots,sigma_a_m,sigma_r_m,seed,success,finishing_time_s,failure,reason
ablation,True,,,,537266697,True,191.4,,every goal holds exactly one released robot
ablation,True,,,,690637451,True,90.0,,every goal holds exactly one released robot
ablation,False,,,,1451639359,False,,time-out,"time-out with robot_3, robot_4 not stopped; \
no robot on goal 0, 1"
swarm-size,,4,,,1087463817,False,,time-out,time-out with robot_1 not released; no robot on goal 1
diffusion,,,0.05,0.065,2519510352,True,141.4,,every goal holds exactly one released robot
diffusion,,,0.05,0.065,40545
'''
RELEASED = "every goal holds exactly one released robot"


def test_a_trials_csv_of_the_paper_sweep_reads_back_as_rows_of_its_points(tmp_path):
    path = tmp_path / "trials.csv"
    path.write_text(PAPER_CSV, encoding="utf-8")
    points = paper_points("paper", world_config.load(None))
    rows = read_rows(path, points)
    assert rows == [
        TrialRow("ablation", {"repellent": True}, 537266697, True, 191.4, "", RELEASED),
        TrialRow("ablation", {"repellent": True}, 690637451, True, 90.0, "", RELEASED),
        TrialRow("ablation", {"repellent": False}, 1451639359, False, None, "time-out",
                 "time-out with robot_3, robot_4 not stopped; no robot on goal 0, 1"),
        TrialRow("swarm-size", {"robots": 4}, 1087463817, False, None, "time-out",
                 "time-out with robot_1 not released; no robot on goal 1"),
        TrialRow("diffusion", {"sigma_a_m": 0.05, "sigma_r_m": 0.065}, 2519510352, True, 141.4,
                 "", RELEASED)]  # the line cut short is left out
    assert [[p for p in points if r.belongs_to(p)] for r in rows] == [
        [points[0]], [points[0]], [points[1]], [points[3]], [points[8]]]
    # Written again, the rows are the file's finished lines, byte for byte.
    log = TrialLog(tmp_path / "again.csv", points, rows)
    log.close()
    assert (tmp_path / "again.csv").read_bytes() == PAPER_CSV.replace("\n", "\r\n").rsplit(
        "diffusion,,,0.05,0.065,40545", 1)[0].encode()


def test_a_row_as_cells_and_back():
    points = custom_points_of({"repellent.half_life_s": [None, 30.0], "robots.count": [2]})
    row = TrialRow.of(points[1], Outcome(7, False, None, "time-out", "a, \"quoted\" reason"))
    assert row == TrialRow("custom", {"repellent.half_life_s": 30.0, "robots.count": 2}, 7,
                           False, None, "time-out", "a, \"quoted\" reason")
    assert row.cells() == {"experiment": "custom", "repellent.half_life_s": "30.0",
                           "robots.count": "2", "seed": "7", "success": "False",
                           "finishing_time_s": "", "failure": "time-out",
                           "reason": "a, \"quoted\" reason"}
    assert TrialRow.from_cells(row.cells(), points) == row
    won = TrialRow.of(points[0], Outcome(8, True, 12.5, "time-out", "done"))
    assert (won.failure, won.cells()["repellent.half_life_s"], won.cells()["finishing_time_s"]) \
        == ("", "", "12.5")  # a success has no failure; None is an empty cell
    assert TrialRow.from_cells(won.cells(), points) == won
    assert TrialRow.from_cells({**won.cells(), "success": "yes"}, points) is None
    assert TrialRow.from_cells({**won.cells(), "reason": None}, points) is None  # cut short
    assert TrialRow.from_cells({**won.cells(), "robots.count": "3"}, points) is None
    assert (won.belongs_to(points[0]), won.belongs_to(points[1])) == (True, False)


def custom_points_of(grid: dict[str, list[object]]):
    """The points of a custom grid on the paper's world."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "spec.yaml"
        spec.write_text(json.dumps({"grid": grid}))
        return custom_points(spec, world_config.load(None))
