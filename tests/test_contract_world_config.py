"""The world configuration: paper defaults, strict YAML loading, goal grids and placement."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from colcos_interfaces_py.world import (
    PAPER_GRIDS,
    Sensing,
    WorldConfig,
    load,
    with_overrides,
    with_repellent,
)
from colcos_arena.errors import PlacementError
from colcos_arena.placement import (
    compact_rows,
    goal_grid,
    goal_positions,
    goal_rows,
    initial_poses,
)
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.settings import check_record, from_mapping, replace_path, to_plain
from colcos_interfaces_py.spec import DEFAULT_SPEC

R = DEFAULT_SPEC.radius_m


def _yaml(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "world.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _load_error(tmp_path: Path, text: str) -> str:
    with pytest.raises(ConfigError) as info:
        load(_yaml(tmp_path, text))
    return str(info.value)


def test_defaults_are_the_papers() -> None:
    cfg = load(None)
    assert (cfg.arena.width_m, cfg.arena.height_m) == (1.43, 0.80)
    assert (cfg.arena.pixels_x, cfg.arena.pixels_y) == (1920, 1080)
    assert (cfg.attractive.sigma_x_m, cfg.attractive.sigma_y_m, cfg.attractive.rho) == (
        0.06, 0.06, 0.0)
    assert (cfg.repellent.sigma_x_m, cfg.repellent.sigma_y_m, cfg.repellent.rho) == (
        0.075, 0.075, 0.0)
    assert cfg.robots.count == 6
    assert goal_grid(cfg) == (3, 2)
    assert cfg.attractive.enabled and cfg.repellent.enabled and cfg.controller.release
    assert cfg.controller.base_speed_m_s == 0.04
    assert cfg.trial.sensing is Sensing.SCREEN
    assert cfg.dt_ns == 200_000_000 and cfg.dt == 0.2
    assert cfg == WorldConfig()


def test_empty_yaml_is_the_defaults(tmp_path: Path) -> None:
    assert load(_yaml(tmp_path, "")) == WorldConfig()
    assert load(_yaml(tmp_path, "# nothing\n")) == WorldConfig()


def test_yaml_values_are_read(tmp_path: Path) -> None:
    cfg = load(_yaml(tmp_path, "attractive: {sigma_x_m: 0.05, sigma_y_m: 0.05}\n"
                               "robots: {count: 4}\ntrial: {seed: 9, sensing: analytic}\n"
                               "goals: {spacing_m: [0.2, 0.25]}\n"))
    assert cfg.attractive.sigma_x_m == 0.05 and cfg.robots.count == 4
    assert cfg.trial.seed == 9 and cfg.trial.sensing is Sensing.ANALYTIC
    assert cfg.goals.spacing_m == (0.2, 0.25)
    assert isinstance(cfg.goals.spacing_m[0], float)


@pytest.mark.parametrize("text, message", [
    ("foo: 1", "unknown key world.foo; valid keys of world: arena, attractive, controller, "
               "goals, repellent, robots, species, trial"),
    ("arena: {widht_m: 1.0}", "unknown key world.arena.widht_m; valid keys of world.arena: "
                              "height_m, pixels_x, pixels_y, width_m"),
    ("robots: {placement: {gapm: 0.01}}",
     "unknown key world.robots.placement.gapm; valid keys of world.robots.placement: gap_m, "
     "goal_clearance_m, max_attempts, wall_clearance_m"),
])
def test_unknown_key_names_it_and_lists_valid_keys(tmp_path: Path, text: str,
                                                   message: str) -> None:
    assert _load_error(tmp_path, text) == message


@pytest.mark.parametrize("text, message", [
    ("robots: {count: six}", "world.robots.count = 'six': expected an integer"),
    ("robots: {count: 2.5}", "world.robots.count = 2.5: expected an integer"),
    ("arena: {pixels_x: 100.0}", "world.arena.pixels_x = 100.0: expected an integer"),
    ("attractive: {sigma_x_m: true}", "world.attractive.sigma_x_m = True: expected a number"),
    ("attractive: {sigma_x_m: fast}", "world.attractive.sigma_x_m = 'fast': expected a number"),
    ("repellent: {enabled: 'no'}", "world.repellent.enabled = 'no': expected true or false"),
    ("trial: {sensing: camera}",
     "world.trial.sensing = 'camera': expected one of 'screen', 'analytic'"),
    ("goals: {spacing_m: [0.2]}", "world.goals.spacing_m = [0.2]: expected a list of 2 values"),
    ("goals: {spacing_m: 0.2}", "world.goals.spacing_m = 0.2: expected a list"),
    ("arena: 3", "world.arena = 3: expected a mapping of keys"),
    ("- a\n- b\n", "world = ['a', 'b']: expected a mapping of keys"),
])
def test_wrong_type_names_key_and_value(tmp_path: Path, text: str, message: str) -> None:
    assert _load_error(tmp_path, text) == message


@pytest.mark.parametrize("text, message", [
    ("attractive: {sigma_x_m: -0.1}", "world.attractive.sigma_x_m = -0.1: expected >= 0.001"),
    ("trial: {t_out_s: 0}", "world.trial.t_out_s = 0.0: expected > 0.0"),
    ("controller: {stop_threshold: 300}",
     "world.controller.stop_threshold = 300.0: expected <= 255.0"),
    ("attractive: {sigma_x_m: .nan}", "world.attractive.sigma_x_m = nan: expected a finite number"),
    ("repellent: {rho: 1.0}", "world.repellent.rho = 1.0: expected <= 0.99"),
    ("trial: {success_tolerance_m: .inf}",
     "world.trial.success_tolerance_m = inf: expected a finite number"),
])
def test_out_of_range_names_key_and_value(tmp_path: Path, text: str, message: str) -> None:
    assert _load_error(tmp_path, text) == message


@pytest.mark.parametrize("text, key, value", [
    ("trial: {seed: -1}", "world.trial.seed", "-1"),
    ("goals: {grid: [2, 0]}", "world.goals.grid[1]", "0"),
    ("robots: {count: 0}", "world.robots.count", "0"),
])
def test_out_of_range_integers(tmp_path: Path, text: str, key: str, value: str) -> None:
    message = _load_error(tmp_path, text)
    assert message.startswith(f"{key} = {value}")
    assert "expected >= " in message


def test_cross_field_errors(tmp_path: Path) -> None:
    assert _load_error(tmp_path, "controller: {guide_threshold: 240}") == (
        "world.controller: guide_threshold 240.0 must be <= stop_threshold 235.0")
    assert "world.controller.release = False but world.repellent.enabled = True" in _load_error(
        tmp_path, "controller: {release: false}")
    assert "attractive.enabled = false" in _load_error(tmp_path, "attractive: {enabled: false}")
    assert _load_error(tmp_path, "robots: {count: 2, poses: [[0.1, 0.1, 0.0]]}") == (
        "world.robots.poses has 1 poses, expected world.robots.count = 2")
    assert "trial.control_rate_hz = 3.0" in _load_error(tmp_path, "trial: {control_rate_hz: 3}")


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigError, match=r"config file '.*missing\.yaml' cannot be read"):
        load(missing)
    assert _load_error(tmp_path, "a: [1,\n").startswith(
        f"config file {str(tmp_path / 'world.yaml')!r} is not valid YAML")


def test_repellent_disabled_in_yaml_also_stops_releasing(tmp_path: Path) -> None:
    cfg = load(_yaml(tmp_path, "repellent: {enabled: false}\n"))
    assert cfg.repellent.enabled is False
    assert cfg.controller.release is False
    assert dataclasses.replace(cfg.controller, release=True) == WorldConfig().controller
    # With other controller keys alongside.
    cfg = load(_yaml(tmp_path, "repellent: {enabled: false}\n"
                               "controller: {turn_gain_m_s_rad: 0.05}\n"))
    assert cfg.controller.release is False and cfg.controller.turn_gain_m_s_rad == 0.05


def test_partial_repellent_section_keeps_the_repellent_defaults(tmp_path: Path) -> None:
    # A YAML that sets one repellent key leaves the others at the repellent's defaults
    # (sigma 0.075, peak 1.3), exactly as the same override does.
    cfg = load(_yaml(tmp_path, "repellent: {sigma_x_m: 0.09}\n"))
    assert cfg.repellent == load(None, {"repellent.sigma_x_m": 0.09}).repellent
    assert (cfg.repellent.sigma_y_m, cfg.repellent.peak) == (0.075, 1.3)
    cfg = load(_yaml(tmp_path, "repellent: {enabled: false}\n"))
    assert cfg.repellent == dataclasses.replace(WorldConfig().repellent, enabled=False)


def test_overrides() -> None:
    cfg = load(None, {"repellent.enabled": False, "trial.seed": 4, "attractive.sigma_x_m": 0.07})
    assert (cfg.repellent.enabled, cfg.controller.release) == (False, False)
    assert cfg.trial.seed == 4 and cfg.attractive.sigma_x_m == 0.07
    cfg = with_overrides(load(None), {"controller.release": False})
    assert (cfg.repellent.enabled, cfg.controller.release) == (False, False)
    back = with_repellent(cfg, True)
    assert back == WorldConfig()
    with pytest.raises(ConfigError, match=r"^repellent.enabled = 0: expected true or false$"):
        load(None, {"repellent.enabled": 0})
    with pytest.raises(ConfigError, match=r"^world.trial.seed = 'x': expected an integer$"):
        load(None, {"trial.seed": "x"})
    with pytest.raises(ConfigError, match=r"^unknown key world.trial.sed; valid keys of "
                                          r"world.trial: control_rate_hz, image_period_s, mode, "):
        load(None, {"trial.sed": 1})
    with pytest.raises(ConfigError, match=r"^world.trial.t_out_s = -5.0: expected > 0.0$"):
        load(None, {"trial.t_out_s": -5})


def test_check_record_catches_values_set_in_code() -> None:
    cfg = dataclasses.replace(WorldConfig(), trial=dataclasses.replace(WorldConfig().trial,
                                                                        t_out_s=-1.0))
    with pytest.raises(ConfigError, match=r"^world.trial.t_out_s = -1.0: expected > 0.0$"):
        check_record(cfg, "world")


def test_replace_path_and_to_plain_round_trip() -> None:
    cfg = replace_path(WorldConfig(), "trial.sensing", "analytic", "world")
    assert cfg.trial.sensing is Sensing.ANALYTIC
    plain = to_plain(cfg)
    assert plain["trial"]["sensing"] == "analytic"
    assert plain["goals"]["spacing_m"] == [0.22, 0.22]
    assert from_mapping(WorldConfig, plain, "world") == cfg


# --- goal grids -----------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 4, 6, 8, 10, 12])
def test_paper_goal_grids(n: int) -> None:
    cfg = load(None, {"robots.count": n})
    cols, rows = PAPER_GRIDS[n]
    assert cols * rows == n
    assert goal_grid(cfg) == (cols, rows)
    goals = goal_positions(cfg)
    assert goals.shape == (n, 2)
    np.testing.assert_allclose(goals.mean(axis=0), [1.43 / 2, 0.80 / 2], atol=1e-12)
    xs = np.unique(np.round(goals[:, 0], 12))
    ys = np.unique(np.round(goals[:, 1], 12))
    assert (len(xs), len(ys)) == (cols, rows)
    np.testing.assert_allclose(np.diff(xs), 0.22, atol=1e-12)
    np.testing.assert_allclose(np.diff(ys), 0.22, atol=1e-12)
    # Row by row (y), x increasing within a row.
    np.testing.assert_allclose(goals[:cols, 1], ys[0], atol=1e-12)
    np.testing.assert_allclose(goals[:cols, 0], xs, atol=1e-12)
    d = np.linalg.norm(goals[:, None] - goals[None], axis=-1) + np.eye(n)
    assert d.min() == pytest.approx(0.22, abs=1e-12)


def test_paper_grids_are_the_papers() -> None:
    assert PAPER_GRIDS == {2: (2, 1), 4: (2, 2), 6: (3, 2), 8: (4, 2), 10: (5, 2), 12: (4, 3)}
    goals = goal_positions(load(None))
    np.testing.assert_allclose(goals, [[0.495, 0.29], [0.715, 0.29], [0.935, 0.29],
                                       [0.495, 0.51], [0.715, 0.51], [0.935, 0.51]], atol=1e-12)


@pytest.mark.parametrize("count, max_cols, rows", [
    (1, 7, [1]), (2, 7, [2]), (3, 7, [2, 1]), (4, 7, [2, 2]), (5, 7, [3, 2]), (7, 7, [4, 3]),
    (13, 7, [7, 6]), (14, 7, [7, 7]), (15, 7, [5, 5, 5]), (20, 7, [7, 7, 6]),
    (29, 7, [6, 6, 6, 6, 5]), (3, 1, [1, 1, 1]), (2, 1, [2])])
def test_compact_rows(count: int, max_cols: int, rows: list[int]) -> None:
    assert compact_rows(count, max_cols) == rows
    assert sum(rows) == count and max(rows) - min(rows) <= 1 and rows == sorted(rows)[::-1]
    with pytest.raises(ConfigError, match="goal count 0: expected >= 1"):
        compact_rows(0, max_cols)


def test_a_count_without_a_paper_grid_gets_the_compact_layout() -> None:
    cfg = load(None, {"robots.count": 5})
    assert goal_grid(cfg) is None and goal_rows(cfg) == [3, 2]
    np.testing.assert_allclose(goal_positions(cfg), [
        [0.495, 0.29], [0.715, 0.29], [0.935, 0.29], [0.605, 0.51], [0.825, 0.51]], atol=1e-12)
    one = goal_positions(load(None, {"robots.count": 1}))
    np.testing.assert_allclose(one, [[0.715, 0.4]], atol=1e-12)
    cfg = load(None, {"robots.count": 5, "goals.grid": [5, 1]})
    np.testing.assert_allclose(goal_positions(cfg)[:, 0], 0.715 + 0.22 * np.arange(-2, 3),
                               atol=1e-12)


def test_a_compact_layout_that_does_not_fit_is_refused_with_the_count_that_fits() -> None:
    assert goal_rows(load(None, {"robots.count": 28})) == [7, 7, 7, 7]  # fits, just
    cfg = load(None, {"robots.count": 29})  # the schema is valid; the layout does not fit
    with pytest.raises(ConfigError) as info:
        goal_positions(cfg)
    assert str(info.value).startswith(
        "world.robots.count = 29: the compact goal layout (rows [6, 6, 6, 6, 5], spacing "
        "[0.22, 0.22] m) does not fit: goal [")
    assert str(info.value).endswith(
        "lies outside the 1.43 x 0.8 m arena; at most 28 robots fit it; set goals.grid, "
        "goals.positions or a smaller goals.spacing_m")
    assert len(goal_positions(load(None, {"robots.count": 29, "goals.spacing_m": [0.15, 0.15]
                                          }))) == 29


def test_explicit_goals_and_goals_outside() -> None:
    cfg = load(None, {"robots.count": 2, "goals.positions": [[0.3, 0.3], [1.0, 0.5]]})
    np.testing.assert_array_equal(goal_positions(cfg), [[0.3, 0.3], [1.0, 0.5]])
    cfg = load(None, {"robots.count": 2, "goals.positions": [[0.3, 0.3], [1.5, 0.5]]})
    with pytest.raises(ConfigError, match=r"^goal \[1.5, 0.5\] lies outside the 1.43 x 0.8 m "
                                          r"arena$"):
        goal_positions(cfg)


# --- initial placement ----------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 6, 12])
def test_initial_poses_respect_the_placement_rules(n: int) -> None:
    base = load(None, {"robots.count": n})
    rules = base.robots.placement
    goals = goal_positions(base)
    for seed in range(40):
        cfg = replace_path(base, "trial.seed", seed, "world")
        poses = initial_poses(cfg, DEFAULT_SPEC)
        assert poses.shape == (n, 3)
        margin = R + rules.wall_clearance_m
        assert np.all(poses[:, 0] >= margin) and np.all(poses[:, 0] <= 1.43 - margin)
        assert np.all(poses[:, 1] >= margin) and np.all(poses[:, 1] <= 0.80 - margin)
        assert np.all(poses[:, 2] >= -math.pi) and np.all(poses[:, 2] < math.pi)
        to_goal = np.linalg.norm(poses[:, None, :2] - goals[None], axis=-1)
        assert to_goal.min() >= rules.goal_clearance_m
        d = np.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=-1) + 10 * np.eye(n)
        assert d.min() >= 2 * R + rules.gap_m


def test_initial_poses_are_a_function_of_the_seed() -> None:
    base = load(None)
    by_seed = {s: initial_poses(replace_path(base, "trial.seed", s, "world"), DEFAULT_SPEC)
               for s in range(10)}
    for s in range(10):
        again = initial_poses(replace_path(base, "trial.seed", s, "world"), DEFAULT_SPEC)
        np.testing.assert_array_equal(again, by_seed[s])
    for a in range(10):
        for b in range(a + 1, 10):
            assert not np.any(np.isclose(by_seed[a], by_seed[b]).all(axis=-1))


def test_initial_poses_explicit() -> None:
    cfg = load(None, {"robots.count": 2, "robots.poses": [[0.2, 0.3, 1.0], [0.5, 0.6, -1.0]]})
    np.testing.assert_array_equal(initial_poses(cfg, DEFAULT_SPEC),
                                  [[0.2, 0.3, 1.0], [0.5, 0.6, -1.0]])


def test_impossible_placement_raises() -> None:
    cfg = load(None, {"robots.placement.goal_clearance_m": 5.0,
                      "robots.placement.max_attempts": 100})
    with pytest.raises(PlacementError) as info:
        initial_poses(cfg, DEFAULT_SPEC)
    assert str(info.value) == ("placed 0 of 6 robots in 100 attempts: the placement rules "
                               "(gap_m, goal_clearance_m, wall_clearance_m) leave too little "
                               "room")
    cfg = load(None, {"robots.placement.wall_clearance_m": 0.5})
    with pytest.raises(PlacementError, match=r"^wall_clearance_m 0.5 leaves no room in the "
                                             r"1.43 x 0.8 m arena$"):
        initial_poses(cfg, DEFAULT_SPEC)
