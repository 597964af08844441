"""stats.rank_sum against the values scipy.stats.mannwhitneyu(method="asymptotic") gives for
the same samples (scipy 1.x, computed once; scipy is not a dependency)."""

from __future__ import annotations

import math

import pytest

from colcos_experiments.stats import RankSum, UniformMean, mid_rank, rank_sum, uniform_mean

INF = math.inf


def test_every_value_of_one_side_below_the_other() -> None:
    result = rank_sum([1.0, 2.0], [3.0, 4.0])
    assert (result.u, result.a_below) == (0.0, 1.0)
    assert result.p == pytest.approx(0.2452781168067728, rel=1e-12)
    assert result.z == pytest.approx(-1.5 / math.sqrt(5 / 3), rel=1e-12)  # < 0: a sooner
    # Swapped: the same p, the other direction.
    swapped = rank_sum([3.0, 4.0], [1.0, 2.0])
    assert (swapped.u, swapped.a_below) == (4.0, 0.0)
    assert swapped.p == pytest.approx(result.p, rel=1e-12)
    assert swapped.z == pytest.approx(-result.z, rel=1e-12)


def test_failures_tie_with_each_other_above_every_success() -> None:
    # Pairs with a > b: inf > 2, inf > 3, and inf = inf counts a half.
    result = rank_sum([INF, 1.0], [INF, 2.0, 3.0])
    assert result.u == 2.5
    assert result.a_below == pytest.approx(1 - 2.5 / 6, rel=1e-12)
    assert (result.z, result.p) == (0.0, 1.0)  # within the continuity correction


def test_ties_and_failures_on_both_sides() -> None:
    result = rank_sum([1, 2, 2, 3, 7, 7, 7], [2, 3, 3, 5, INF, INF])
    assert result.u == 15.0
    assert result.p == pytest.approx(0.42363416957896616, rel=1e-12)


def test_the_rehearsals_of_seeds_1_to_10_against_their_simulations() -> None:
    rehearsed = [66.8, 33.4, 205.8, INF, 140.6, 66.6, 77.2, 80.8, 222.2, 194.8]
    simulated = [248.6, 134.2, 238.4, 311.0, 143.2, 92.4, 101.2, 194.6, 284.0, 395.2]
    result = rank_sum(rehearsed, simulated)
    assert (result.u, result.a_below) == (28.0, 0.72)
    assert result.p == pytest.approx(0.10410988966022681, rel=1e-12)


def test_all_values_equal_is_no_difference() -> None:
    assert rank_sum([5.0, 5.0], [5.0]) == RankSum(u=1.0, z=0.0, p=1.0, a_below=0.5)
    assert rank_sum([INF], [INF, INF]) == RankSum(u=1.0, z=0.0, p=1.0, a_below=0.5)


def test_one_value_a_side() -> None:
    result = rank_sum([1.0], [2.0])
    assert (result.u, result.a_below, result.p) == (0.0, 1.0, 1.0)


@pytest.mark.parametrize("a, b, match", [
    ([], [1.0], "values on both sides, got 0 and 1"),
    ([1.0], [], "values on both sides, got 1 and 0"),
    ([math.nan], [1.0], "NaN among the values"),
])
def test_bad_input_is_refused(a, b, match) -> None:
    with pytest.raises(ValueError, match=match):
        rank_sum(a, b)


def test_mid_rank_counts_ties_a_half() -> None:
    assert mid_rank(2.0, [1.0, 2.0, 3.0, 4.0]) == 0.375  # 1 below, 1 tie
    assert mid_rank(0.0, [1.0, 2.0]) == 0.0
    assert mid_rank(9.0, [1.0, 2.0]) == 1.0
    assert mid_rank(INF, [1.0, INF, INF, INF]) == 0.625  # failures tie with failures
    with pytest.raises(ValueError, match="mid_rank needs a sample, got none"):
        mid_rank(1.0, [])
    with pytest.raises(ValueError, match="NaN among the values"):
        mid_rank(math.nan, [1.0])


def test_uniform_mean_of_ranks() -> None:
    # Mean 0.75 of 3 ranks: z = 0.25 / sqrt(1 / 36) = 1.5.
    result = uniform_mean([0.5, 0.75, 1.0])
    assert (result.n, result.mean) == (3, 0.75)
    assert result.z == pytest.approx(1.5, rel=1e-12)
    assert result.p == pytest.approx(math.erfc(1.5 / math.sqrt(2.0)), rel=1e-12)
    assert uniform_mean([0.5]) == UniformMean(1, 0.5, 0.0, 1.0)
    with pytest.raises(ValueError, match="uniform_mean needs ranks, got none"):
        uniform_mean([])
    with pytest.raises(ValueError, match=r"ranks must lie in \[0, 1\], got \[1.5\]"):
        uniform_mean([1.5])
