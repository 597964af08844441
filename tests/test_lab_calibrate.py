"""colcos-calibrate: the trends on hand-made summaries, the spec's checks, and a tiny study
end to end (outputs, determinism, an interrupted and resumed study)."""

from __future__ import annotations

import csv

import optuna
import pytest
from optuna.trial import TrialState

from colcos_experiments import calibrate
from colcos_experiments.calibration_score import (
    TRENDS,
    UNMEASURED,
    Objective,
    RigCell,
    measures,
    violations,
)
from colcos_experiments.calibration_spec import load
from colcos_experiments.errors import SweepError
from colcos_experiments.stats import summarise
from colcos_experiments.sweep import Outcome
from colcos_interfaces_py import world as world_config
from support import ROOT


def point(experiment, params, successes, trials, times=()):
    """A point's summary as a sweep writes it: ``successes`` of ``trials``, T_f ``times``."""
    times = list(times) or [100.0] * successes
    rows = [Outcome(0, True, t, "", "") for t in times]
    rows += [Outcome(0, False, None, "time-out", "")] * (trials - successes)
    return {"experiment": experiment, "params": params, **summarise(rows)}


def paper_table(s_r_n, t_f_n, s_r_sigma, t_f_sigma, both=1.0, single=0.0, trials=10):
    """Summaries of the paper's 12 points from S_r per point and mean T_f (None: no success)."""
    def at(experiment, params, s_r, t_f):
        k = round(s_r * trials)
        if (k == 0) != (t_f is None):
            raise ValueError(f"S_r {s_r} with T_f {t_f}: a T_f exactly when a trial succeeds")
        return point(experiment, params, k, trials, [t_f] * k)
    table = [at("ablation", {"repellent": True}, both, 100.0 if both else None),
             at("ablation", {"repellent": False}, single, 100.0 if single else None)]
    table += [at("swarm-size", {"robots": n}, s, t)
              for n, s, t in zip((2, 4, 6, 8, 10, 12), s_r_n, t_f_n)]
    table += [at("diffusion", {"sigma_a_m": s, "sigma_r_m": round(s + 0.015, 6)}, r, t)
              for s, r, t in zip((0.05, 0.06, 0.07, 0.08), s_r_sigma, t_f_sigma)]
    return table


ALL = {"single_pheromone_max": 0.2, "both_pheromones_min": 0.9, "n_drop_min": 0.2,
       "sigma_drop_min": 0.15, "t_f_rise_n_min": 0.0, "t_f_rise_sigma_max": 0.0}


def test_the_paper_trends_measured_on_a_table_where_they_hold():
    table = paper_table([1.0, 1.0, 0.9, 0.9, 0.8, 0.1], [100, 200, 300, 400, 500, 600],
                        [1.0, 1.0, 0.9, 0.4], [400, 300, 300, 200], both=0.9, single=0.1)
    m = measures(table)
    assert m["single_pheromone"] == 0.1 and m["both_pheromones"] == 0.9
    assert m["n_drop"] == pytest.approx((0.8 - 0.1) - 0.1)  # less the largest fall before
    assert m["sigma_drop"] == pytest.approx((0.9 - 0.4) - 0.1)
    assert m["t_f_rise_n"] == pytest.approx(50.0 * 10 / 350.0)  # 50 s a robot over 2..12
    assert m["t_f_rise_sigma"] == pytest.approx(-6000.0 * 0.03 / 300.0)  # slope -6000 s/m
    assert all(v <= 0 for v in violations(table, ALL))
    assert violations(table, {"both_pheromones_min": 0.95})[0] == pytest.approx(0.05)


@pytest.mark.parametrize(("s_r", "t_f", "expected"), [
    # no success anywhere: the drops are 0 and no T_f can rise or fall
    (0.0, None, {"n_drop": 0.0, "sigma_drop": 0.0, "t_f_rise_n": None,
                 "t_f_rise_sigma": None}),
    # every trial succeeds at the same time: no drop, T_f flat
    (1.0, 100.0, {"n_drop": 0.0, "sigma_drop": 0.0, "t_f_rise_n": 0.0,
                  "t_f_rise_sigma": 0.0}),
])
def test_trends_at_0_and_100_percent_success(s_r, t_f, expected):
    table = paper_table([s_r] * 6, [t_f] * 6, [s_r] * 4, [t_f] * 4, both=s_r, single=s_r)
    m = measures(table)
    assert {k: m[k] for k in expected} == pytest.approx(expected)
    got = dict(zip(ALL, violations(table, ALL)))
    assert got["n_drop_min"] == pytest.approx(0.2)
    if t_f is None:
        assert got["t_f_rise_n_min"] == got["t_f_rise_sigma_max"] == UNMEASURED
    else:
        assert [got["t_f_rise_n_min"], got["t_f_rise_sigma_max"]] == pytest.approx(
            [0.0, 0.0], abs=1e-12)  # a least-squares slope of a flat line


def test_missing_t_f_and_a_single_point():
    table = paper_table([1.0, 1.0, 0.0, 0.0, 0.0, 0.0], [100, 300, None, None, None, None],
                        [0.0, 0.0, 0.0, 1.0], [None, None, None, 250.0])
    assert measures(table)["t_f_rise_n"] == pytest.approx(1.0)  # two points with a T_f
    assert measures(table)["t_f_rise_sigma"] is None  # only one has one
    assert measures(table)["sigma_drop"] == pytest.approx(0.0 - 1.0 - 0.0)  # a rise: < 0
    one = [point("ablation", {"repellent": True}, 7, 10)]
    assert measures(one) == {"single_pheromone": None, "both_pheromones": 0.7, "n_drop": None,
                             "sigma_drop": None, "t_f_rise_n": None, "t_f_rise_sigma": None}
    assert violations(one, {"both_pheromones_min": 0.9, "n_drop_min": 0.2}) == [
        pytest.approx(0.2), UNMEASURED]


def test_objectives_median_t_f_and_the_rig_distance():
    table = [point("swarm-size", {"robots": 6}, 3, 4, [50.0, 70.0, 200.0]),
             point("swarm-size", {"robots": 12}, 0, 4)]
    assert Objective("median_t_f", "swarm-size", {"robots": 6}).value(table, 900.0) == 70.0
    assert Objective("median_t_f", "swarm-size", {"robots": 12}).value(table, 900.0) == 900.0
    rig = Objective("rig_distance", rig=(
        RigCell("swarm-size", {"robots": 6}, "success_rate", 0.95),  # (0.75 - 0.95) / 0.1
        RigCell("swarm-size", {"robots": 6}, "median", 130.0),  # (70 - 130) / 60
        RigCell("swarm-size", {"robots": 12}, "mean", 840.0)))  # (900 - 840) / 60
    assert rig.value(table, 900.0) == pytest.approx(((4 + 1 + 1) / 3) ** 0.5)
    assert set(TRENDS) == set(ALL)


TINY = """\
name: tiny
base: {trial.t_out_s: 25}
experiments: [ablation]
grid_spec: grid.yaml
params:
  controller.wander_interval_s: {type: float, low: 1.0, high: 20.0, log: true}
  controller.guide_threshold: {type: int, low: 20, high: 60}
  controller.avoid_straight_s: {type: categorical, choices: [0.2, 0.3]}
enqueue:
  - {controller.wander_interval_s: 8.0, controller.guide_threshold: 40,
     controller.avoid_straight_s: 0.3}
candidates: 4
trials_per_point: 2
seed: 11
sampler: {startup_candidates: 2}
constraints: {single_pheromone_max: 0.2, both_pheromones_min: 0.5}
objectives: [{kind: median_t_f, experiment: custom, params: {robots.count: 2}}]
"""


@pytest.fixture
def tiny(tmp_path):
    (tmp_path / "grid.yaml").write_text("grid: {robots.count: [2]}\n")
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return path


def trials_of(out):
    study = optuna.load_study(study_name="tiny", storage=f"sqlite:///{out / 'study.db'}")
    return study.get_trials(states=(TrialState.COMPLETE,))


def test_a_tiny_study_writes_its_outputs_and_repeats_exactly(tiny, tmp_path, capsys):
    assert calibrate.main([str(tiny), "--out", str(tmp_path / "a"), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert [line.split(":")[0] for line in err.splitlines() if line.startswith("candidate")] \
        == [f"candidate {k}/4 (#{k - 1})" for k in range(1, 5)]
    out = tmp_path / "a"
    done = trials_of(out)
    assert len(done) == 4 and done[0].params == {"controller.wander_interval_s": 8.0,
                                                 "controller.guide_threshold": 40,
                                                 "controller.avoid_straight_s": 0.3}
    assert set(done[0].constraints) == {"single_pheromone_max", "both_pheromones_min"}
    spec = load(tiny)
    best = sorted((out / "best").glob("rank-*.yaml"))
    assert len(best) == 3
    number = int(best[0].stem.rsplit("-", 1)[1])
    assert world_config.load(best[0]) == spec.world(done[number].params)
    with open(out / "candidates.csv", newline="") as f:
        assert [r["state"] for r in csv.DictReader(f)] == ["COMPLETE"] * 4
    for name in ("pareto.png", "importances.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "# Calibration study tiny" in (out / "report.md").read_text()
    assert calibrate.main([str(tiny), "--out", str(tmp_path / "b"), "--workers", "2"]) == 0
    assert [(t.params, t.values) for t in trials_of(tmp_path / "b")] == [
        (t.params, t.values) for t in done]


def test_an_interrupted_study_resumes_to_the_uninterrupted_one(tiny, tmp_path, monkeypatch,
                                                               capsys):
    whole = tmp_path / "whole"
    assert calibrate.main([str(tiny), "--out", str(whole), "--workers", "1"]) == 0
    real = calibrate.score
    calls = []

    def interrupted_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)
    monkeypatch.setattr(calibrate, "score", interrupted_third)
    cut = tmp_path / "cut"
    assert calibrate.main([str(tiny), "--out", str(cut), "--workers", "1"]) == 130
    assert "--resume continues the study" in capsys.readouterr().err
    assert len(trials_of(cut)) == 2
    monkeypatch.setattr(calibrate, "score", real)
    assert calibrate.main([str(tiny), "--out", str(cut), "--workers", "1"]) == 2
    assert "holds a study already; give --resume" in capsys.readouterr().err
    assert calibrate.main([str(tiny), "--out", str(cut), "--resume", "--seed", "12"]) == 2
    assert "seed differ from the study's" in capsys.readouterr().err
    assert calibrate.main([str(tiny), "--out", str(cut), "--resume", "--workers", "1"]) == 0
    resumed = trials_of(cut)
    assert len(resumed) == 4
    assert [(t.params, t.values, t.constraints) for t in resumed] == [
        (t.params, t.values, t.constraints) for t in trials_of(whole)]
    study = optuna.load_study(study_name="tiny", storage=f"sqlite:///{cut / 'study.db'}")
    assert [t.state for t in study.trials].count(TrialState.FAIL) == 1


def test_candidates_the_world_refuses_are_skipped(tmp_path, capsys):
    (tmp_path / "grid.yaml").write_text("grid: {robots.count: [2]}\n")
    spec = tmp_path / "refuse.yaml"
    spec.write_text(TINY.replace("""  controller.guide_threshold: {type: int, low: 20, high: 60}
""", """  controller.avoid_turn_min_rad: {type: float, low: 1.0, high: 3.0}
  controller.avoid_turn_max_rad: {type: float, low: 1.5, high: 3.0}
""").replace("""enqueue:
  - {controller.wander_interval_s: 8.0, controller.guide_threshold: 40,
     controller.avoid_straight_s: 0.3}
""", "").replace("candidates: 4", "candidates: 6").replace("trials_per_point: 2",
                                                          "trials_per_point: 1"))
    assert calibrate.main([str(spec), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    study = optuna.load_study(study_name="tiny", storage=f"sqlite:///{tmp_path / 'o/study.db'}")
    refused = [t for t in study.trials if t.state is TrialState.FAIL]
    assert len([t for t in study.trials if t.state is TrialState.COMPLETE]) == 6
    assert refused and all("avoid_turn_min_rad" in t.user_attrs["invalid"]
                           and t.params["controller.avoid_turn_min_rad"]
                           > t.params["controller.avoid_turn_max_rad"] for t in refused)
    assert capsys.readouterr().err.count(" refused: ") == len(refused)


@pytest.mark.parametrize(("change", "message"), [
    ({"name: tiny": "nme: tiny"}, "key (top level).nme is unknown"),
    ({"type: int": "type: integer"},
     "params.controller.guide_threshold.type = 'integer': expected one of float, int"),
    ({"low: 20, high: 60": "low: 60, high: 20"},
     "params.controller.guide_threshold.high = 20.0: expected > low (60.0)"),
    ({"low: 1.0, high: 20.0, log: true": "low: 0.0, high: 20.0, log: true"},
     "params.controller.wander_interval_s.log = True: expected true or false (true needs "
     "low > 0)"),
    ({"controller.guide_threshold: {": "controller.guide_treshold: {"},
     "unknown key world.controller.guide_treshold"),
    ({"low: 20, high: 60": "low: 20, high: 300"},
     "params.controller.guide_threshold = 'high': expected ranges whose ends the world "
     "accepts, all at once (world.controller.guide_threshold = 300.0: expected <= 255.0)"),
    ({"choices: [0.2, 0.3]": "choices: []"},
     "params.controller.avoid_straight_s.choices = []: expected a non-empty list"),
    ({"both_pheromones_min: 0.5": "both_min: 0.5"}, "key constraints.both_min is unknown"),
    ({"single_pheromone_max: 0.2": "n_drop_min: 0.2"},
     "constraints.n_drop_min = 0.2: expected experiments to include 'swarm-size'"),
    ({"kind: median_t_f": "kind: mean_t_f"},
     "objectives[0].kind = 'mean_t_f': expected median_t_f or rig_distance"),
    ({"robots.count: 2}}]": "robots.count: 3}}]"},
     "expected a point of the study: ablation repellent=True; ablation repellent=False; "
     "custom robots.count=2"),
    ({"controller.guide_threshold: 40,": "controller.guide_threshold: 70,"},
     "enqueue[0].controller.guide_threshold = 70: expected a value in"),
    ({"trials_per_point: 2": "trials_per_point: 0"},
     "trials_per_point = 0: expected an integer >= 1"),
    ({"experiments: [ablation]": "experiments: [ablation, swarm]"},
     "experiments = ['ablation', 'swarm']: expected 'paper' or a list of ablation, "
     "swarm-size, diffusion"),
    ({"base: {trial.t_out_s: 25}": "base: {trial.t_out_s: -60}"},
     "calibration spec base: world.trial.t_out_s = -60.0: expected > 0.0"),
])
def test_bad_specs_are_refused_with_the_key_the_value_and_what_was_expected(
        tiny, change, message):
    text = TINY
    for old, new in change.items():
        assert old in text
        text = text.replace(old, new)
    tiny.write_text(text)
    with pytest.raises(SweepError) as info:
        load(tiny)
    assert message in str(info.value)


def test_a_rig_table_is_read_and_checked(tiny, tmp_path):
    rig = tmp_path / "rig.csv"
    rig.write_text("experiment,repellent,success_rate,t_f_median_s\n"
                   "ablation,True,0.9,75.5\nablation,False,0.05,\n")
    tiny.write_text(TINY.replace("objectives: [{kind: median_t_f, experiment: custom, params: "
                                 "{robots.count: 2}}]",
                                 "objectives: [{kind: rig_distance, table: rig.csv}]"))
    objective = load(tiny).objectives[0]
    assert objective.rig == (RigCell("ablation", {"repellent": True}, "success_rate", 0.9),
                             RigCell("ablation", {"repellent": True}, "median", 75.5),
                             RigCell("ablation", {"repellent": False}, "success_rate", 0.05))
    rig.write_text("experiment,robots,success_rate\nswarm-size,6,0.9\n")
    with pytest.raises(SweepError, match="line 2: .* names no point of the study"):
        load(tiny)


def test_the_study_spec_in_config_holds_the_paper_and_starts_from_the_defaults():
    spec = load(ROOT / "config" / "calibrate-time-scale.yaml")
    assert spec.base == world_config.load(None)  # the paper's fixed values: the defaults
    assert len(spec.points(spec.base)) == 12 and set(spec.constraints) == set(ALL)
    assert spec.world(spec.enqueue[0]) == world_config.load(None)
