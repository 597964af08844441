"""bench/rehearsal_vs_sim.py --analyse: rehearsed finishing times against the engine's."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from colcos_arena import placement
from colcos_experiments import engine, stats
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.spec import DEFAULT_SPEC
from support import ROOT

FIELDS = ["seed", "rehearsal_success", "rehearsal_t_f_s", "sim_success", "sim_t_f_s"]


@pytest.fixture
def bench(bench_module: Callable[[str], ModuleType]) -> ModuleType:
    return bench_module("rehearsal_vs_sim")


def write_csv(path: Path, rows: list[dict[str, object]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as f:
        out = csv.DictWriter(f, fieldnames=FIELDS)
        out.writeheader()
        out.writerows(rows)
    return path


def test_a_failure_is_beyond_t_out(bench: ModuleType) -> None:
    assert bench.t_f_or_inf("True", "12.5", 400.0, "x") == 12.5
    assert bench.t_f_or_inf("True", "400", 400.0, "x") == 400.0
    assert bench.t_f_or_inf("False", "", 400.0, "x") == math.inf


@pytest.mark.parametrize("success, t_f, match", [
    ("true", "1.0", "x:3: success 'true': expected True or False"),
    ("True", "", "x:3: T_f '' of a success: expected seconds"),
    ("True", "400.5", "x:3: T_f 400.5 s: expected 0 to T_out 400 s"),
    ("True", "-1", "x:3: T_f -1 s: expected 0 to T_out 400 s"),
])
def test_cells_it_cannot_read_are_refused(bench: ModuleType, success, t_f, match) -> None:
    with pytest.raises(bench.AnalysisError, match=match):
        bench.t_f_or_inf(success, t_f, 400.0, "x:3")


def test_the_analysis_compares_with_the_engine_over_the_population(bench, tmp_path) -> None:
    # Three rehearsals in two CSVs (one a failure), against the engine's seeds 1..5.
    first = write_csv(tmp_path / "a.csv", [
        {"seed": 1, "rehearsal_success": True, "rehearsal_t_f_s": 5.0, "sim_success": True,
         "sim_t_f_s": 30.0},
        {"seed": 2, "rehearsal_success": False, "rehearsal_t_f_s": "", "sim_success": True,
         "sim_t_f_s": 20.0}])
    second = write_csv(tmp_path / "b.csv", [
        {"seed": 7, "rehearsal_success": True, "rehearsal_t_f_s": 9.0, "sim_success": False,
         "sim_t_f_s": ""}])
    out = tmp_path / "analysis"
    assert bench.analyse([first, second], 5, 2, 40.0, out) == 0
    report = json.loads((out / "analysis.json").read_text())
    config = world_config.load(ROOT / "config" / "paper.yaml",
                               {"robots.count": 2, "trial.t_out_s": 40.0})
    sim = engine.run(config, [1, 2, 3, 4, 5]).sim
    engine_t_f = [sim.trial_time_s(i) if sim.success[i] else math.inf for i in range(5)]
    rehearsed, paired = [5.0, math.inf, 9.0], [30.0, 20.0, math.inf]
    assert report["seeds"] == [1, 2, 7]
    assert report["rehearsal"] == {"n": 3, "successes": 2, "median_t_f_s": 9.0}
    assert report["paired_simulation"] == {"n": 3, "successes": 2, "median_t_f_s": 30.0}
    assert report["engine"]["n"] == 5
    assert report["engine"]["successes"] == sum(map(math.isfinite, engine_t_f))
    median = sorted(engine_t_f)[2]
    assert report["engine"]["median_t_f_s"] == (median if math.isfinite(median) else None)
    assert report["rehearsal_vs_engine"] == asdict(stats.rank_sum(rehearsed, engine_t_f))
    assert report["paired_simulation_vs_engine"] == asdict(stats.rank_sum(paired, engine_t_f))
    assert report["rehearsal_vs_paired_simulation"] == asdict(stats.rank_sum(rehearsed, paired))
    assert report["rehearsal_sooner_than_its_simulation"] == 2  # 5 < 30 and 9 < inf
    assert (out / "t_f_ecdf.png").stat().st_size > 1000


def test_csvs_and_options_it_cannot_use_are_refused(bench, tmp_path, capsys) -> None:
    row = {"seed": 3, "rehearsal_success": True, "rehearsal_t_f_s": 1.0, "sim_success": True,
           "sim_t_f_s": 2.0}
    out = tmp_path / "out"
    cases = [
        ([write_csv(tmp_path / "empty.csv", [])], 5, "no rows in"),
        ([write_csv(tmp_path / "twice.csv", [row, row])], 5, "a seed appears twice in [3, 3]"),
        ([write_csv(tmp_path / "seed.csv", [{**row, "seed": "x"}])], 5,
         "seed.csv:2: seed 'x': expected an integer >= 0"),
        ([write_csv(tmp_path / "ok.csv", [row])], 0, "--population 0: expected an integer >= 1"),
        ([tmp_path / "missing.csv"], 5, "missing.csv"),
    ]
    narrow = tmp_path / "narrow.csv"
    narrow.write_text("seed,rehearsal_success\n1,True\n", encoding="utf-8")
    cases.append(([narrow], 5, "narrow.csv: no column rehearsal_t_f_s, sim_success, sim_t_f_s"))
    for csvs, population, message in cases:
        assert bench.analyse(csvs, population, 2, 40.0, out) == 2
        assert message in capsys.readouterr().err
    assert not out.exists()


def test_rehearsals_that_all_failed_have_no_median(bench, tmp_path) -> None:
    rows = [{"seed": seed, "rehearsal_success": False, "rehearsal_t_f_s": "",
             "sim_success": True, "sim_t_f_s": 10.0 + seed} for seed in (4, 5, 6)]
    out = tmp_path / "analysis"
    assert bench.analyse([write_csv(tmp_path / "f.csv", rows)], 3, 2, 40.0, out) == 0
    report = json.loads((out / "analysis.json").read_text())
    assert report["rehearsal"] == {"n": 3, "successes": 0, "median_t_f_s": None}
    assert report["paired_simulation"] == {"n": 3, "successes": 3, "median_t_f_s": 15.0}
    assert report["rehearsal_vs_paired_simulation"]["a_below"] == 0.0
    assert report["rehearsal_sooner_than_its_simulation"] == 0


def test_per_seed_ranks_among_trials_from_the_seeds_start_poses(bench, tmp_path) -> None:
    rows = [{"seed": 2, "rehearsal_success": True, "rehearsal_t_f_s": 4.0, "sim_success": True,
             "sim_t_f_s": 30.0},
            {"seed": 5, "rehearsal_success": False, "rehearsal_t_f_s": "", "sim_success": False,
             "sim_t_f_s": ""}]
    out = tmp_path / "analysis"
    assert bench.analyse([write_csv(tmp_path / "a.csv", rows)], 2, 2, 40.0, out,
                         per_seed=4) == 0
    per_seed = json.loads((out / "analysis.json").read_text())["per_seed"]
    streams = list(range(bench.STREAMS_FROM, bench.STREAMS_FROM + 4))
    expected = []
    for seed, r, s in ((2, 4.0, 30.0), (5, math.inf, math.inf)):
        base = world_config.load(ROOT / "config" / "paper.yaml", {
            "robots.count": 2, "trial.t_out_s": 40.0, "trial.seed": seed})
        poses = placement.initial_poses(base, DEFAULT_SPEC)
        sim = engine.run(world_config.load(ROOT / "config" / "paper.yaml", {
            "robots.count": 2, "trial.t_out_s": 40.0, "robots.poses": poses.tolist()}),
            streams).sim
        sample = [sim.trial_time_s(i) if sim.success[i] else math.inf for i in range(4)]
        expected.append((stats.mid_rank(r, sample), stats.mid_rank(s, sample)))
    assert per_seed["trials_per_seed"] == 4
    assert [(r["seed"], r["rehearsal_rank"], r["sim_rank"]) for r in per_seed["seeds"]] == [
        (2, *expected[0]), (5, *expected[1])]
    assert per_seed["rehearsal_ranks"] == asdict(stats.uniform_mean([e[0] for e in expected]))
    assert per_seed["sim_ranks"] == asdict(stats.uniform_mean([e[1] for e in expected]))
    assert bench.analyse([write_csv(tmp_path / "b.csv", rows)], 2, 2, 40.0, out,
                         per_seed=-1) == 2


def test_start_poses_given_and_a_seeds_streams_are_that_seeds_trial(bench) -> None:
    # What per-seed ranking rests on: a seed's trial is its start poses plus its streams.
    for seed in (3, 8):
        base = world_config.load(ROOT / "config" / "paper.yaml", {
            "robots.count": 3, "trial.t_out_s": 60.0, "trial.seed": seed})
        poses = placement.initial_poses(base, DEFAULT_SPEC)
        given = world_config.load(ROOT / "config" / "paper.yaml", {
            "robots.count": 3, "trial.t_out_s": 60.0, "robots.poses": poses.tolist()})
        assert bench.engine_t_f(given, [seed]) == bench.engine_t_f(base, [seed])
        a, b = engine.run(given, [seed]).sim, engine.run(base, [seed]).sim
        np.testing.assert_array_equal(a.poses, b.poses)
