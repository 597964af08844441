"""Pheromones that evaporate, diffuse and emit: the exact time evolution, the species
layers, the screen, and the paper's static case pinned."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np
import pytest

from colcos_interfaces_py import world as config
from colcos_experiments import engine
from colcos_arena import evolution, pheromones
from colcos_interfaces_py.world import ArenaConfig, Emission, PheromoneConfig, Sensing, Source
from colcos_arena.field import field, levels, screen_value
from colcos_interfaces_py.screen import pixel_centre
from colcos_arena.sensors import layer_levels
from colcos_arena.trial import Simulation
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.spec import BLUE, DEFAULT_SPEC, GREEN, RED

SIGMA = 0.05
D = 2e-4  # m^2/s: the variance doubles in SIGMA^2 / (2 D) = 6.25 s


def _spec(**kw: object) -> PheromoneConfig:
    return dataclasses.replace(PheromoneConfig(sigma_x_m=SIGMA, sigma_y_m=SIGMA), **kw)


def _at(spec: PheromoneConfig, points: np.ndarray, age: float) -> np.ndarray:
    """Field of one deposit at the origin, ``age`` s old, at ``points[P, 2]``."""
    return evolution.field(points[None], np.zeros((1, 1, 2)), np.zeros((1, 1)),
                           np.ones((1, 1), dtype=bool), spec, age)[0]


def test_an_instant_deposit_spreads_with_variance_sigma2_plus_2dt() -> None:
    spec = _spec(diffusion_m2_s=D)
    for age in (0.0, 3.0, 40.0):
        var = SIGMA ** 2 + 2 * D * age
        r = np.array([[0.0, 0.0], [0.03, 0.0], [0.02, -0.05]])
        want = spec.k / (2 * math.pi * var) * np.exp(-(r ** 2).sum(1) / (2 * var))
        np.testing.assert_allclose(_at(spec, r, age), want, rtol=1e-13, atol=0)


def test_mass_is_conserved_while_spreading_and_halves_every_half_life() -> None:
    spec = _spec(diffusion_m2_s=D, half_life_s=10.0)
    xs = np.linspace(-1.0, 1.0, 801)  # 2.5 mm grid, far wider than 8 sigma at 20 s
    cell = (xs[1] - xs[0]) ** 2
    for age, left in ((0.0, 1.0), (10.0, 0.5), (20.0, 0.25)):
        mass = evolution.grid(xs, xs, np.zeros((1, 2)), np.zeros(1), np.ones(1, dtype=bool),
                              spec, age).sum() * cell
        assert mass == pytest.approx(spec.k * left, rel=1e-9)


def test_a_continuous_emitter_without_diffusion_is_the_closed_form() -> None:
    centre = np.zeros((1, 2))
    grow = _spec(emission=Emission.CONTINUOUS)
    assert _at(grow, centre, 30.0)[0] == pytest.approx(30.0 * grow.peak, rel=1e-13)
    fade = _spec(emission=Emission.CONTINUOUS, half_life_s=5.0)
    lam = math.log(2) / 5.0
    assert _at(fade, centre, 30.0)[0] == pytest.approx(fade.peak * (1 - math.exp(-lam * 30))
                                                      / lam, rel=1e-13)


def test_a_diffusing_emitter_at_its_centre_is_k_over_4_pi_d_log() -> None:
    # Without decay the time integral at r = 0 is K / (4 pi D) ln(1 + 2 D t / sigma^2).
    spec = _spec(emission=Emission.CONTINUOUS, diffusion_m2_s=D)
    for age in (1.0, 30.0, 600.0):
        want = spec.k / (4 * math.pi * D) * math.log(1 + 2 * D * age / SIGMA ** 2)
        assert _at(spec, np.zeros((1, 2)), age)[0] == pytest.approx(want, rel=1e-9)


def test_the_emitter_quadrature_is_within_1e_7_of_one_sixteen_times_finer(
        monkeypatch: pytest.MonkeyPatch) -> None:
    spec = _spec(emission=Emission.CONTINUOUS, diffusion_m2_s=D, half_life_s=20.0)
    r = np.array([[0.0, 0.0], [0.04, 0.0], [0.1, 0.1], [0.3, 0.0]])
    got = _at(spec, r, 120.0)
    fine_x, fine_w = np.polynomial.legendre.leggauss(16 * evolution.NODES)
    monkeypatch.setattr(evolution, "_GL_X", fine_x)
    monkeypatch.setattr(evolution, "_GL_W", fine_w)
    fine = _at(spec, r, 120.0)
    assert np.abs(got - fine).max() < 1e-7  # full scale is 1.0; one 8-bit level is 1/255
    assert fine[0] > fine[1] > fine[2] > fine[3] > 0


def test_the_static_case_through_the_evolution_code_equals_eq_3() -> None:
    spec = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.08)
    rng = np.random.default_rng(3)
    points, sources = rng.uniform(0, 0.8, (2, 9, 2)), rng.uniform(0, 0.8, (2, 5, 2))
    active = rng.uniform(size=(2, 5)) < 0.7
    static = field(points, sources, active, spec)
    # half_life huge and no diffusion: the same Gaussians through the evolution code
    slow = dataclasses.replace(spec, half_life_s=1e9)
    evolved = evolution.field(points, sources, np.zeros((2, 5)), active, slow, 0.0)
    # The cut-off is a circle there and a box here: a term between the two is below
    # exp(-8^2 / 2) of its peak (1.0 here), and there are 5 sources.
    np.testing.assert_allclose(evolved, static, rtol=1e-13, atol=5 * math.exp(-32.0))


def test_deposits_made_later_than_now_add_nothing() -> None:
    spec = _spec(diffusion_m2_s=D)
    sources = np.array([[[0.0, 0.0], [0.01, 0.0]]])
    t0 = np.array([[0.0, 5.0]])
    on = np.ones((1, 2), dtype=bool)
    early = evolution.field(np.zeros((1, 1, 2)), sources, t0, on, spec, 4.0)
    alone = evolution.field(np.zeros((1, 1, 2)), sources[:, :1], t0[:, :1], on[:, :1], spec, 4.0)
    assert early.tolist() == alone.tolist()
    assert evolution.field(np.zeros((1, 1, 2)), sources, t0, on, spec, 5.0)[0, 0] > early[0, 0]


ARENA = ArenaConfig(width_m=0.4, height_m=0.3, pixels_x=160, pixels_y=120)


def test_the_rendered_grid_is_the_sensed_field_at_the_pixel_centres() -> None:
    for rho in (0.0, 0.4):
        spec = dataclasses.replace(_spec(diffusion_m2_s=D, half_life_s=30.0), rho=rho)
        sources = np.array([[0.1, 0.1], [0.25, 0.2], [0.3, 0.05]])
        t0 = np.array([0.0, 2.0, 7.0])
        on = np.array([True, True, False])
        rows, cols = np.arange(ARENA.pixels_y), np.arange(ARENA.pixels_x)
        xs = pixel_centre(np.zeros(1, dtype=np.int64), cols, ARENA)[..., 0]
        ys = pixel_centre(rows, np.zeros(1, dtype=np.int64), ARENA)[..., 1]
        got = evolution.grid(xs, ys, sources, t0, on, spec, 9.0)
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
        points = pixel_centre(rr.ravel(), cc.ravel(), ARENA)
        sensed = evolution.field(points[None], sources[None], t0[None], on[None], spec, 9.0)[0]
        np.testing.assert_allclose(got.ravel(), sensed, rtol=1e-14, atol=1e-17)


def _world(**kw: object) -> config.WorldConfig:
    return config.load(None, {"robots.count": 2, "trial.t_out_s": 30.0, **kw})


def test_screen_and_sensors_agree_for_an_evolving_world() -> None:
    cfg = _world(**{"repellent.diffusion_m2_s": D, "repellent.half_life_s": 15.0,
                    "arena.pixels_x": 480, "arena.pixels_y": 270})
    sim = Simulation(cfg, [1], DEFAULT_SPEC)
    sim.poses[0, :, :2] = [[0.5, 0.4], [0.9, 0.35]]
    sim.wheels[:] = 0.0
    assert sim.release(0, 0) is None  # released
    for _ in range(40):
        sim.advance()
    image = sim.image(0)
    points = pixel_centre(np.array([100, 135, 150]), np.array([160, 180, 200]), cfg.arena)
    layers = pheromones.layers(cfg, sim.goals, sim.release_xy, sim.released,
                               sim.release_step * cfg.dt)
    four = np.concatenate([points, points[:1]])[None, None]  # [1, 1, 4, 2]: one robot
    sensed = layer_levels(four, layers, sim.time_s, cfg.arena, Sensing.SCREEN, DEFAULT_SPEC)
    pixels = image[[100, 135, 150, 100], [160, 180, 200, 160]]
    assert sensed[0, 0].astype(np.uint8).tolist() == pixels.tolist()
    assert pixels[:, RED].max() > 0


def test_a_static_world_keeps_its_image_an_evolving_one_renews_it_once_a_period() -> None:
    for cfg, bumps in ((_world(), 0), (_world(**{"repellent.half_life_s": 10.0,
                                                  "trial.image_period_s": 0.5}), 6)):
        sim = Simulation(cfg, [1], DEFAULT_SPEC)
        before = sim.field_version
        for _ in range(15):  # 3 s at 5 Hz
            sim.advance()
        assert sim.field_version - before == bumps


def test_a_repellent_that_evaporates_fades_on_the_screen() -> None:
    cfg = _world(**{"repellent.half_life_s": 10.0})
    sim = Simulation(cfg, [1], DEFAULT_SPEC)
    sim.poses[0, 0, :2] = [0.3, 0.3]
    assert sim.release(0, 0) is None  # released
    row, col = 1080 - int(0.3 / 0.8 * 1080) - 1, int(0.3 / 1.43 * 1920)
    seen = []
    for _ in range(2):
        seen.append(int(sim.image(0)[row, col, RED]))
        for _ in range(50):  # 10 s: one half-life
            sim.advance()
    # 1.3 full scale saturates at first; one half-life on it is 0.65 of full scale
    assert seen[0] == 255
    assert seen[1] == int(np.floor(levels(np.array(
        evolution.decay(cfg.repellent, np.array(10.0)) * cfg.repellent.peak))))


def test_extra_species_mix_into_their_channel() -> None:
    trail = {"name": "trail", "channel": "green", "points": [[0.3, 0.3, 0.0], [0.5, 0.3, 0.0]],
             "peak": 0.6}  # the second point 0.2 m away adds about half a level
    second = {"name": "more", "channel": "green", "points": [[0.3, 0.3, 0.0]], "peak": 0.3}
    one = _world(species=[trail])
    both = _world(species=[trail, second])
    img_one, img_both = Simulation(one, [1], DEFAULT_SPEC).image(0), Simulation(
        both, [1], DEFAULT_SPEC).image(0)
    row, col = 1080 - int(0.3 / 0.8 * 1080) - 1, int(0.3 / 1.43 * 1920)
    centre = pixel_centre(np.array([row]), np.array([col]), one.arena)[None]
    spec_a, spec_b = one.species[0], both.species[1]
    a = levels(field(centre, np.array([[[0.3, 0.3], [0.5, 0.3]]]), np.ones((1, 2), bool),
                     spec_a))
    b = levels(field(centre, np.array([[[0.3, 0.3]]]), np.ones((1, 1), bool), spec_b))
    assert img_one[row, col, GREEN] == screen_value(a)[0, 0] == 153  # 0.6 * 255, + 0.5
    assert img_both[row, col, GREEN] == screen_value(a + b)[0, 0] == 230  # + 0.3 * 255
    assert (img_one[..., BLUE] == img_both[..., BLUE]).all()
    assert (img_one[..., RED] == 0).all()


def test_a_robot_can_follow_another_channel() -> None:
    cfg = _world(species=[{"name": "trail", "channel": "green",
                           "points": [[0.7, 0.4, 0.0]]}],
                 **{"controller.attractive_channel": "green"})
    assert cfg.controller.attractive_channel.index == GREEN
    with pytest.raises(ConfigError, match=r"^world.controller.attractive_channel = 'green': "
                                          r"no pheromone is drawn in that channel"):
        _world(**{"controller.attractive_channel": "green"})


@pytest.mark.parametrize(("species", "message"), [
    ({"name": "x"}, (r"^world.species\[0\].points has 0 points with world.species\[0\].source "
                    r"= 'points': expected points exactly when the source is 'points'$")),
    ({"source": "goals", "points": [[0.1, 0.1, 0]]}, r"^world.species\[0\].points has 1 "),
    ({"points": [[2.0, 0.1, 0]]}, (r"^world.species\[0\].points\[0\] = \[2.0, 0.1\]: expected "
                                  r"a point inside the 1.43 x 0.8 m arena$")),
    ({"points": [[0.1, 0.1, 0]], "half_life_s": 0}, (r"^world.species\[0\].half_life_s = 0.0: "
                                                    r"expected > 0.0$")),
    ({"points": [[0.1, 0.1, 0]], "emission": "pulse"},
     r"^world.species\[0\].emission = 'pulse': expected one of 'instant', 'continuous'$"),
])
def test_bad_species_are_refused_naming_the_key(species: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        _world(species=[species])


def test_species_sources_follow_goals_and_releases() -> None:
    cfg = _world(species=[{"name": "g", "source": "goals", "channel": "green"},
                          {"name": "r", "source": "release", "channel": "green"}])
    sim = Simulation(cfg, [1], DEFAULT_SPEC)
    sim.step = 3
    assert sim.release(0, 1) is None  # released
    sim.step = 5
    assert sim.release(0, 0) is None  # released
    layers = pheromones.layers(cfg, sim.goals, sim.release_xy, sim.released,
                               sim.release_step * cfg.dt)
    assert [(lay.channel, lay.fixed) for lay in layers] == [(BLUE, True), (RED, False),
                                                            (GREEN, True), (GREEN, False)]
    assert layers[2].sources is sim.goals
    for layer in layers[1], layers[3]:  # the releases, in the order they were made
        assert layer.sources[0].tolist() == sim.release_xy[0, [1, 0]].tolist()
        assert layer.active.tolist() == [[True, True]]
        assert layer.t0.tolist() == [[3 * cfg.dt, 5 * cfg.dt]]
    assert [s.source for s in cfg.species] == [Source.GOALS, Source.RELEASE]


def test_the_paper_worlds_give_the_pinned_results() -> None:
    # Digest of commit d3e743b's engine (before any species existed), same script: engine runs
    # of the paper world (12 seeds, screen sensing) and of a 4-robot analytic world.
    cfg = config.load(None, {"trial.t_out_s": 120.0})
    sim = engine.run(cfg, list(range(1, 13))).sim
    h = hashlib.sha256()
    for a in (sim.poses, sim.release_xy, sim.release_step, sim.finish_step, sim.success):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(sim.image(int(np.argmax(sim.released.sum(1)))).tobytes())
    cfg2 = config.load(None, {"trial.t_out_s": 60.0, "trial.sensing": "analytic",
                              "robots.count": 4})
    h.update(engine.run(cfg2, [5, 6, 7]).sim.poses.tobytes())
    assert int(sim.released.sum()) == 58
    assert h.hexdigest() == "9ffd8db40f81d5e697a77ad9505e79755b3e1dc8fe548a12a74be6023953ce85"


def test_the_screen_shows_the_field_of_the_last_render_until_the_next() -> None:
    cfg = _world(**{"trial.image_period_s": 1.0})  # dt 0.2 s: a render every 5 steps
    releases = np.array([[-1, 7], [12, -1]])
    got = [pheromones.image_steps(cfg, k, releases).tolist() for k in (0, 4, 5, 7, 9, 12, 14)]
    assert got == [[0, 0], [0, 0], [5, 5], [7, 5], [7, 5], [10, 12], [10, 12]]


@pytest.mark.parametrize("sensing", ["screen", "analytic"])
def test_screen_sensors_read_the_shown_image_analytic_ones_the_field_now(sensing: str) -> None:
    cfg = _world(**{"repellent.half_life_s": 5.0, "trial.sensing": sensing})
    sim = Simulation(cfg, [1], DEFAULT_SPEC)
    sim.poses[0, 0] = [0.3, 0.3, 0.0]
    assert sim.release(0, 0) is None  # released
    sim.poses[0, 1] = [0.36, 0.3, 0.0]  # 6 cm away, standing still
    seen = []
    for _ in range(6):  # steps 0..5: the image is re-rendered at step 5 (1 s)
        seen.append(int(sim.readings()[0][0, 1, :, 0].sum()))  # red counts of robot 2
        sim.advance()
    if sensing == "screen":
        assert seen[0] == seen[4] > seen[5]  # the screen changes once a period
    else:
        assert seen == sorted(seen, reverse=True) and len(set(seen)) == 6  # fades every step


def test_emitter_panels_double_from_the_variance_doubling_time() -> None:
    spec = _spec(emission=Emission.CONTINUOUS, diffusion_m2_s=D)  # doubling time 6.25 s
    owner, nodes, weights = evolution._quadrature(spec, np.array([30.0, 3.0]))
    n = evolution.NODES
    assert owner.tolist() == [0] * (4 * n) + [1] * n  # [0, 6.25, 12.5, 25, 30] and [0, 3]
    for panel, (lo, hi) in enumerate([(0, 6.25), (6.25, 12.5), (12.5, 25), (25, 30)]):
        inside = nodes[panel * n:(panel + 1) * n]
        assert ((inside > lo) & (inside < hi)).all()
        assert weights[panel * n:(panel + 1) * n].sum() == pytest.approx(hi - lo, rel=1e-14)
    assert weights[owner == 1].sum() == pytest.approx(3.0, rel=1e-14)


def test_an_emitter_field_does_not_depend_on_the_other_trials_of_the_batch() -> None:
    spec = _spec(emission=Emission.CONTINUOUS, diffusion_m2_s=D, half_life_s=40.0)
    points = np.array([[[0.1, 0.1], [0.2, 0.15]], [[0.5, 0.5], [0.52, 0.5]]])
    sources = np.array([[[0.12, 0.1]], [[0.5, 0.45]]])
    t0 = np.array([[9.0], [-200.0]])  # the second trial's emitter is far older: more panels
    on = np.ones((2, 1), dtype=bool)
    both = evolution.field(points, sources, t0, on, spec, 10.0)
    alone = evolution.field(points[:1], sources[:1], t0[:1], on[:1], spec, 10.0)
    assert both[:1].tolist() == alone.tolist()


def _emitter_by_trapezoids(spec: PheromoneConfig, r2: float, age: float) -> float:
    """The emitter's time integral at squared distance ``r2``, summed independently of
    ``evolution``: trapezoids on 200,000 geometrically spaced ages (fine near u = 0)."""
    u = np.concatenate([[0.0], np.geomspace(1e-7, age, 200_000)])
    var = spec.sigma_x_m ** 2 + 2 * spec.diffusion_m2_s * u
    lam = 0.0 if spec.half_life_s is None else math.log(2) / spec.half_life_s
    f = spec.k * np.exp(-lam * u) / (2 * math.pi * var) * np.exp(-r2 / (2 * var))
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(u)))


@pytest.mark.parametrize("half_life", [None, 600.0, 20.0, 2.0, 0.05])
@pytest.mark.parametrize("diffusion", [1e-6, 1e-5, 2e-4])
def test_the_emitter_equals_an_independent_integration(half_life: float | None,
                                                       diffusion: float) -> None:
    # Half-lives shorter than sigma^2 / 2D need panels that start at h / 2 too: with
    # panels too long, at h = 2 s, D = 1e-6 the centre would be 27 levels low.
    spec = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=0.045, half_life_s=half_life,
                           diffusion_m2_s=diffusion, emission=Emission.CONTINUOUS)
    radii = np.array([0.0, 0.03, 0.1, 0.25])
    got = _at(spec, np.stack([radii, np.zeros(4)], axis=1), 600.0)
    want = [_emitter_by_trapezoids(spec, r * r, 600.0) for r in radii]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)  # one 8-bit level: 4e-3


def test_points_that_appear_later_are_absent_until_then_static_or_not() -> None:
    # A static species' t0 counts: a point at t0 = 100 s is not sensed at t = 0.
    late = {"name": "late", "channel": "green", "points": [[0.3, 0.3, 2.0]]}
    cfg = _world(species=[late])
    assert pheromones.evolving(cfg)  # the screen must change when it appears
    sim = Simulation(cfg, [1], DEFAULT_SPEC)
    sim.poses[0, 0] = [0.3, 0.3, 0.0]
    row, col = 1080 - int(0.3 / 0.8 * 1080) - 1, int(0.3 / 1.43 * 1920)
    seen = []
    for _ in range(16):  # 3 s at 5 Hz; the image period is 1 s
        seen.append((int(sim.readings()[0][0, 0, :, GREEN].max()),
                     int(sim.image(0)[row, col, GREEN])))
        sim.advance()
    assert seen[:10] == [(0, 0)] * 10  # until t = 2 s
    assert seen[10][0] > 0 and seen[10][1] == 254 and seen[15] == seen[10]  # peak 1.0: 254.99
    assert not pheromones.evolving(_world(species=[{**late, "points": [[0.3, 0.3, 0.0]]}]))


def test_a_release_species_needs_the_repellent_and_a_disabled_species_no_points() -> None:
    with pytest.raises(ConfigError, match=r"^world.species\[0\].source = 'release' with "
                                          r"world.repellent.enabled = false: expected "):
        _world(**{"repellent.enabled": False},
               species=[{"source": "release", "channel": "green"}])
    assert _world(species=[{"enabled": False}]).species[0].enabled is False
