"""Pheromones that evaporate and diffuse: the exact time evolution of Gaussian deposits.

An instantaneous deposit made at t0 with covariance S0 (eq. 1's sigma_x, sigma_y, rho) is,
at age a = t - t0, the Gaussian of covariance S0 + 2 D a I (free diffusion with coefficient
D keeps a Gaussian a Gaussian), with its mass K times 2^(-a / half-life) (evaporation). A
continuous emitter, emitting K per second from t0, is the time integral of those:

    c(x, t) = integral_0^a  K 2^(-u / h) G(x; S0 + 2 D u) du

Without diffusion the integral is K G(x; S0) times the closed form of the decay's integral.
With diffusion it is summed by Gauss-Legendre quadrature over panels that double in length
(the kernel and the decay change fastest while the deposit is young), ``NODES`` nodes a
panel; each node is a Gaussian term like an instantaneous deposit. tests/test_world_evolution.py
checks the sum against an independent fine integration (trapezoids on a geometric grid)
for half-lives from 0.05 s to none: within 1e-6 of full scale, far below one 8-bit level.

Every pheromone here is a set of *terms*: Gaussians with their own centre, covariance and
weight. Field values are in full-scale units (1.0 = screen level 255), as in ``field``.
The cut-off is a box of ``cutoff_sigmas`` standard deviations (widest axis) about each
term's centre, the same rule in sensing and rendering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_interfaces_py.world import Emission, PheromoneConfig

NODES = 8  # Gauss-Legendre nodes per panel of a continuous emitter's time integral
_GL_X, _GL_W = np.polynomial.legendre.leggauss(NODES)


def decay(spec: PheromoneConfig, age: np.ndarray) -> np.ndarray:
    """Fraction of a deposit's mass left at ``age`` (s): 2^(-age / half-life), or 1."""
    if spec.half_life_s is None:
        return np.ones_like(age, dtype=np.float64)
    return np.exp2(-np.asarray(age, dtype=np.float64) / spec.half_life_s)


def decay_integral(spec: PheromoneConfig, age: np.ndarray) -> np.ndarray:
    """Integral of ``decay`` over [0, age]: what a continuous emitter without diffusion
    has emitted and kept by then, in seconds of emission."""
    age = np.asarray(age, dtype=np.float64)
    if spec.half_life_s is None:
        return age
    rate = math.log(2.0) / spec.half_life_s
    return -np.expm1(-rate * age) / rate


def _quadrature(spec: PheromoneConfig, age: np.ndarray) -> tuple[np.ndarray, ...]:
    """(owner, node age, node weight) of the time integral over [0, age] of every deposit,
    in deposit, panel, node order. The panels are 0, a, 2a, 4a, ..., age, where a is the
    shorter of the time diffusion takes to double the narrowest variance and half the
    half-life (the integrand changes fastest while the deposit is young), all of [0, age]
    if that is shorter."""
    first = min(spec.sigma_x_m, spec.sigma_y_m) ** 2 / (2.0 * spec.diffusion_m2_s)
    if spec.half_life_s is not None:
        first = min(first, 0.5 * spec.half_life_s)
    longest = float(age.max(initial=0.0))
    count = 1  # panels up to the oldest deposit's age: first * 2^(count - 1) >= longest
    while first * 2.0 ** (count - 1) < longest:
        count += 1
    k = np.arange(count)
    lo = np.where(k == 0, 0.0, first * np.exp2(k - 1.0))[None, :]  # [1, K]
    hi = np.minimum(first * np.exp2(k.astype(np.float64)), age[:, None])  # [M, K]
    used = (k == 0) | (lo < age[:, None])
    owner, panel = np.nonzero(used)
    lo, hi = lo[0, panel][:, None], hi[owner, panel][:, None]
    nodes = (0.5 * (hi - lo) * _GL_X + 0.5 * (hi + lo)).ravel()
    weights = (0.5 * (hi - lo) * _GL_W).ravel()
    return np.repeat(owner, _GL_X.size), nodes, weights


@dataclass(frozen=True)
class Terms:
    """Gaussian terms: owner index, centre, covariance (var_x, var_y, cov_xy) and weight
    (the term's K: mass in full-scale units times m^2)."""

    owner: np.ndarray  # [T] index of the deposit each term belongs to
    x: np.ndarray
    y: np.ndarray
    var_x: np.ndarray
    var_y: np.ndarray
    cov: np.ndarray
    weight: np.ndarray

    @property
    def size(self) -> int:
        return int(self.owner.size)

    def reach(self, cutoff_sigmas: float) -> np.ndarray:
        """Half-width (m) of each term's cut-off box: ``cutoff_sigmas`` sigmas, widest axis."""
        widest: NDArray[np.float64] = 0.5 * (
            self.var_x + self.var_y + np.sqrt((self.var_x - self.var_y) ** 2
                                              + 4.0 * self.cov * self.cov))
        return cutoff_sigmas * np.sqrt(widest)


def terms(spec: PheromoneConfig, xy: np.ndarray, age: np.ndarray) -> Terms:
    """The Gaussian terms of deposits at ``xy[M, 2]`` made ``age[M]`` seconds ago (>= 0)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    age = np.asarray(age, dtype=np.float64).reshape(-1)
    sx2, sy2 = spec.sigma_x_m ** 2, spec.sigma_y_m ** 2
    cov0 = spec.rho * spec.sigma_x_m * spec.sigma_y_m
    d = spec.diffusion_m2_s
    owner = np.arange(age.size)
    if spec.emission is Emission.INSTANT:
        u, weight = age, spec.k * decay(spec, age)
    elif d == 0.0:
        u, weight = np.zeros_like(age), spec.k * decay_integral(spec, age)
    else:
        owner, u, w = _quadrature(spec, age)
        weight = spec.k * w * decay(spec, u)
    spread = 2.0 * d * u
    return Terms(owner=owner, x=xy[owner, 0], y=xy[owner, 1], var_x=sx2 + spread,
                 var_y=sy2 + spread, cov=np.full(owner.size, cov0), weight=weight)


def value(t: Terms, dx: np.ndarray, dy: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Each term's Gaussian at offsets ``dx, dy`` from its centre (leading axis: terms),
    0 outside its cut-off box ``reach``."""
    inside = (np.abs(dx) <= reach[:, None]) & (np.abs(dy) <= reach[:, None])
    if not t.cov.any():  # the separable products of ``grid``, factor for factor
        gy = np.exp(dy * dy / (-2.0 * t.var_y[:, None]))
        gy *= (t.weight / (2.0 * math.pi) / np.sqrt(t.var_x * t.var_y))[:, None]
        return np.where(inside, gy * np.exp(dx * dx / (-2.0 * t.var_x[:, None])), 0.0)
    det = (t.var_x * t.var_y - t.cov * t.cov)[:, None]
    q = (t.var_y[:, None] * dx * dx - 2.0 * t.cov[:, None] * dx * dy
         + t.var_x[:, None] * dy * dy) / det
    norm = (t.weight / (2.0 * math.pi) / np.sqrt(det[:, 0]))[:, None]
    return np.where(inside, norm * np.exp(-0.5 * q), 0.0)


def field(points: np.ndarray, sources: np.ndarray, t0: np.ndarray, active: np.ndarray,
          spec: PheromoneConfig, t: float | np.ndarray) -> np.ndarray:
    """The field ``[B, P]`` at ``points[B, P, 2]`` at time ``t`` (s; or ``[B]``, each
    trial's) of deposits at ``sources[B, S, 2]`` made at ``t0[B, S]`` (s); inactive ones
    and those made after ``t`` add 0. Terms are added in (deposit, node) order for each
    point."""
    batch, p = points.shape[:2]
    t = np.broadcast_to(np.asarray(t, dtype=np.float64), (batch,))
    trial, source = np.nonzero(active & (t0 <= t[:, None]))
    if trial.size == 0:
        return np.zeros((batch, p))
    tm = terms(spec, sources[trial, source], t[trial] - t0[trial, source])
    owner_trial = trial[tm.owner]
    dx = points[owner_trial, :, 0] - tm.x[:, None]  # [T, P]
    dy = points[owner_trial, :, 1] - tm.y[:, None]
    vals = value(tm, dx, dy, tm.reach(spec.cutoff_sigmas))
    item = (owner_trial[:, None] * p + np.arange(p)).ravel()
    return np.bincount(item, weights=vals.ravel(), minlength=batch * p).reshape(batch, p)


def grid(xs: np.ndarray, ys: np.ndarray, sources: np.ndarray, t0: np.ndarray,
         active: np.ndarray, spec: PheromoneConfig, t: float) -> np.ndarray:
    """The field ``[len(ys), len(xs)]`` of one trial's deposits on a grid of pixel centres.

    Without correlation (rho = 0) every term is a product of an x and a y factor, and the
    sum over terms is one matrix product (BLAS): the same terms as ``field`` at those
    points, added in another order (equal to about 1e-16 relative). With rho != 0 each term
    is evaluated over its cut-off box.
    """
    keep = np.flatnonzero(active & (t0 <= t))
    total = np.zeros((ys.size, xs.size))
    if keep.size == 0:
        return total
    tm = terms(spec, sources[keep], t - t0[keep])
    reach = tm.reach(spec.cutoff_sigmas)
    dx = xs[None, :] - tm.x[:, None]  # [T, W]
    dy = ys[None, :] - tm.y[:, None]  # [T, H]
    if spec.rho == 0.0:
        gx = np.where(np.abs(dx) <= reach[:, None], np.exp(dx * dx / (-2.0 * tm.var_x[:, None])),
                      0.0)
        gy = np.where(np.abs(dy) <= reach[:, None], np.exp(dy * dy / (-2.0 * tm.var_y[:, None])),
                      0.0)
        gy *= (tm.weight / (2.0 * math.pi) / np.sqrt(tm.var_x * tm.var_y))[:, None]
        return gy.T @ gx
    for k in range(tm.size):
        c = np.flatnonzero(np.abs(dx[k]) <= reach[k])
        r = np.flatnonzero(np.abs(dy[k]) <= reach[k])
        if c.size == 0 or r.size == 0:
            continue
        one = Terms(*(np.asarray(a)[k:k + 1] for a in (tm.owner, tm.x, tm.y, tm.var_x,
                                                         tm.var_y, tm.cov, tm.weight)))
        bx = np.broadcast_to(dx[k, c][None, :], (r.size, c.size)).reshape(1, -1)
        by = np.broadcast_to(dy[k, r][:, None], (r.size, c.size)).reshape(1, -1)
        total[r[0]:r[-1] + 1, c[0]:c[-1] + 1] += value(one, bx, by, reach[k:k + 1]).reshape(
            r.size, c.size)
    return total
