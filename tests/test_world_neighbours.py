"""Neighbour search: all pairs and 3 x 3 cells give the same pairs, in order, bit for bit;
and so do the contacts and proximity beams built on it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest

from colcos_arena import collisions, neighbours, sensors
from colcos_interfaces_py.world import ArenaConfig
from colcos_arena.neighbours import Pairs, sum_over, within
from colcos_interfaces_py.spec import DEFAULT_SPEC

CELLS = 0  # CELLS_ABOVE that sends every finite-reach search through the cells
ALL_PAIRS = 10 ** 12  # CELLS_ABOVE that keeps dense searches on all pairs


@dataclass(frozen=True)
class Case:
    items: np.ndarray  # [B, P, 2]
    others: np.ndarray  # [B, S, 2]
    reach: float
    skip_self: bool
    active: np.ndarray | None  # [B, S]
    label: str


def reference(case: Case) -> Pairs:
    """Every pair by a plain loop over trials and items, others in index order."""
    items, others = case.items, case.others
    batch, p = items.shape[:2]
    s = others.shape[1]
    cols: list[list[np.ndarray]] = [[], [], [], [], []]
    for b in range(batch):
        for i in range(p):  # one item at a time, its others in index order
            dx = items[b, i, 0] - others[b, :, 0]
            dy = items[b, i, 1] - others[b, :, 1]
            d2 = dx * dx + dy * dy
            keep = d2 <= case.reach * case.reach
            if case.skip_self and i < s:
                keep[i] = False
            if case.active is not None:
                keep &= case.active[b]
            j = np.flatnonzero(keep)
            for col, values in zip(cols, (np.full(j.size, b * p + i), b * s + j, dx[j], dy[j],
                                          d2[j])):
                col.append(values)
    item, other, dx, dy, d2 = (np.concatenate(c) if c else np.zeros(0) for c in cols)
    return Pairs(item.astype(np.int64), other.astype(np.int64), dx, dy, d2)


def assert_same_pairs(got: Pairs, want: Pairs) -> None:
    got = got.compact()
    assert got.keep is None
    np.testing.assert_array_equal(got.item, want.item)
    np.testing.assert_array_equal(got.other, want.other)
    np.testing.assert_array_equal(got.dx, want.dx)
    np.testing.assert_array_equal(got.dy, want.dy)
    np.testing.assert_array_equal(got.d2, want.d2)


def search(case: Case, monkeypatch: pytest.MonkeyPatch, cells_above: int) -> Pairs:
    monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
    return within(case.items, case.others, case.reach, skip_self=case.skip_self,
                  other_active=case.active)


def _points(rng: np.random.Generator, batch: int, n: int, spread: float, kind: str,
            reach: float) -> np.ndarray:
    if kind == "lattice":  # dyadic lattice, reach a power of two: many pairs at exactly reach
        xy = rng.integers(-12, 12, size=(batch, n, 2)) * (reach / 4.0)
    else:
        xy = rng.uniform(-spread, spread, size=(batch, n, 2))
    if kind == "coincident" and n > 1:
        dup = rng.integers(0, n, size=n // 2)
        xy[:, rng.integers(0, n, size=n // 2)] = xy[:, dup]
    # Trials far apart (and off the origin): each trial's pairs are its own.
    return xy + np.arange(batch)[:, None, None] * np.array([10.0, -7.0]) + 3.0


def random_cases(seed: int) -> Iterator[Case]:
    rng = np.random.default_rng(seed)
    shapes = [(0, 3, 4), (0, 70, 70), (1, 1, 1), (1, 1, 9), (3, 9, 1), (2, 0, 5), (2, 5, 0),
              (1, 40, 40), (3, 25, 25), (2, 17, 60), (4, 12, 12), (1, 90, 90)]
    for batch, p, s in shapes:
        for kind in ("uniform", "coincident", "lattice"):
            for active_kind in ("none", "most", "few", "all-inactive"):
                reach = 0.25 if kind == "lattice" else float(rng.choice([0.05, 0.3, 1.7]))
                spread = float(rng.choice([0.2, 1.0, 4.0]))
                same = p == s and rng.random() < 0.5
                items = _points(rng, batch, p, spread, kind, reach)
                others = items.copy() if same else _points(rng, batch, s, spread, kind, reach)
                active = None
                if active_kind == "most":
                    active = rng.random((batch, s)) < 0.8
                elif active_kind == "few":
                    active = rng.random((batch, s)) < 0.2
                elif active_kind == "all-inactive":
                    active = np.zeros((batch, s), dtype=bool)
                label = f"B{batch} P{p} S{s} {kind} {active_kind} same={same}"
                yield Case(items, others, reach, bool(same), active, label)


CASES = list(random_cases(20261212))


@pytest.mark.parametrize("cells_above", [CELLS, ALL_PAIRS], ids=["cells", "all-pairs"])
def test_random_cases_equal_the_plain_loop(monkeypatch: pytest.MonkeyPatch,
                                           cells_above: int) -> None:
    exact_reach_pairs = 0
    for case in CASES:
        batch, p = case.items.shape[:2]
        if batch == 0 and cells_above == CELLS:
            continue  # an empty batch through the cells fails: test_empty_batch_with_many_...
        want = reference(case)
        got = search(case, monkeypatch, cells_above)
        s = case.others.shape[1]
        sparse = case.active is not None and 2 * case.active.sum() < case.active.size
        if p * s > 0:  # the monkeypatched threshold chose the path
            uses_cells = cells_above == CELLS or sparse
            assert (got.keep is None) == uses_cells, case.label
        try:
            assert_same_pairs(got, want)
        except AssertionError as err:
            raise AssertionError(f"{case.label}: {err}") from err
        exact_reach_pairs += int(np.count_nonzero(want.d2 == case.reach ** 2))
    assert exact_reach_pairs > 100  # the lattice cases do test the boundary d2 == reach^2


def test_cells_and_all_pairs_agree_on_crowded_batches(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(7)
    for batch, n, reach in ((3, 150, 0.1), (1, 400, 0.04), (5, 70, 0.5)):
        xy = rng.uniform(0.0, 1.0, size=(batch, n, 2)) + np.arange(batch)[:, None, None] * 50.0
        active = rng.random((batch, n)) < 0.6
        for skip_self, act in ((True, None), (False, active)):
            case = Case(xy, xy, reach, skip_self, act, f"B{batch} N{n}")
            by_cells = search(case, monkeypatch, CELLS)
            by_pairs = search(case, monkeypatch, ALL_PAIRS)
            assert by_cells.keep is None and by_pairs.keep is not None
            assert_same_pairs(by_cells, by_pairs.compact())
            assert by_cells.item.size > n * batch  # crowded: many pairs besides self-pairs


def test_infinite_reach_lists_every_pair(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(3)
    items, others = rng.normal(size=(2, 3, 2)), rng.normal(size=(2, 4, 2)) * 1e6
    for cells_above in (CELLS, ALL_PAIRS):
        case = Case(items, others, np.inf, False, None, "inf")
        got = search(case, monkeypatch, cells_above).compact()
        assert list(zip(got.item.tolist(), got.other.tolist())) == [
            (b * 3 + i, b * 4 + j) for b in range(2) for i in range(3) for j in range(4)]


def _loop_sums(case: Case) -> np.ndarray:
    """Per item, a sequential sum over the paired others in index order (Python floats)."""
    want = reference(case)
    batch, p = case.items.shape[:2]
    totals = [0.0] * (batch * p)
    for k, dx, dy in zip(want.item.tolist(), want.dx.tolist(), want.dy.tolist()):  # in order
        totals[k] += dx * 1.7 - dy * dy + 0.3
    return np.array(totals)


@pytest.mark.parametrize("cells_above", [CELLS, ALL_PAIRS], ids=["cells", "all-pairs"])
def test_sum_over_adds_in_other_order(monkeypatch: pytest.MonkeyPatch, cells_above: int) -> None:
    checked = 0
    for case in CASES[::3]:
        if case.items.shape[0] == 0 and cells_above == CELLS:
            continue  # see test_empty_batch_with_many_candidates
        got = search(case, monkeypatch, cells_above)
        size = case.items.shape[0] * case.items.shape[1]
        values = got.dx * 1.7 - got.dy * got.dy + 0.3
        np.testing.assert_array_equal(sum_over(got, values, size), _loop_sums(case),
                                      err_msg=case.label)
        checked += got.compact().item.size
    assert checked > 1000


def test_sum_over_is_not_a_pairwise_sum() -> None:
    # 1 + 1e-16 + 1e-16 in order is 1.0; summed pairwise it would be 1.0000000000000002.
    items = np.zeros((1, 1, 2))
    others = np.array([[[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]]])
    pairs = within(items, others, 1.0)
    got = sum_over(pairs, np.array([1.0, 1e-16, 1e-16]), 1)
    assert got[0] == (1.0 + 1e-16) + 1e-16 == 1.0


def test_three_points_on_a_line(monkeypatch: pytest.MonkeyPatch) -> None:
    xy = np.array([[[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]]])
    for cells_above in (CELLS, ALL_PAIRS):
        monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
        got = within(xy, xy, 2.0, skip_self=True).compact()
        assert got.item.tolist() == [0, 1, 1, 2]
        assert got.other.tolist() == [1, 0, 2, 1]
        assert got.dx.tolist() == [-1.0, 1.0, -2.0, 2.0]
        assert got.dy.tolist() == [0.0, 0.0, 0.0, 0.0]
        assert got.d2.tolist() == [1.0, 1.0, 4.0, 4.0]  # (1, 2) is exactly at reach: kept
        with_self = within(xy, xy, 2.0).compact()
        assert list(zip(with_self.item.tolist(), with_self.other.tolist())) == [
            (0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)]


def test_inactive_others_and_flat_batch_indices(monkeypatch: pytest.MonkeyPatch) -> None:
    items = np.array([[[2.0, 0.0]], [[10.0, 10.0]]])
    others = np.array([[[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]],
                       [[10.0, 10.5], [10.0, 9.0], [50.0, 50.0]]])
    active = np.array([[True, False, True], [True, True, True]])
    for cells_above in (CELLS, ALL_PAIRS):
        monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
        got = within(items, others, 1.0, other_active=active).compact()
        assert got.item.tolist() == [0, 1, 1]
        assert got.other.tolist() == [2, 3, 4]  # trial 1's others are 3, 4, 5
        assert got.dx.tolist() == [-1.0, 0.0, 0.0]
        assert got.dy.tolist() == [0.0, -0.5, 1.0]
        none_active = within(items, others, 1.0, other_active=np.zeros((2, 3), bool))
        assert none_active.compact().item.size == 0


def test_masked_fills_pairs_out_of_reach() -> None:
    pairs = within(np.zeros((1, 1, 2)), np.array([[[0.5, 0.0], [2.0, 0.0]]]), 1.0)
    assert pairs.keep is not None and pairs.keep.tolist() == [True, False]
    assert pairs.masked(np.array([7.0, 8.0]), -1.0).tolist() == [7.0, -1.0]


def test_batch_sizes_must_agree() -> None:
    with pytest.raises(ValueError, match=r"\(2, 3, 2\).*\(1, 3, 2\).*batch sizes differ"):
        within(np.zeros((2, 3, 2)), np.zeros((1, 3, 2)), 1.0)


def test_cells_keep_a_pair_exactly_at_reach_with_rounding(monkeypatch: pytest.MonkeyPatch) -> None:
    xy = np.array([[[-0.3, 0.0], [0.0, 0.0], [0.1, 0.0]]])
    assert (0.1 - 0.0) ** 2 <= 0.1 * 0.1  # the pair (1, 2) is within reach as d2 is defined
    monkeypatch.setattr(neighbours, "CELLS_ABOVE", ALL_PAIRS)
    by_pairs = within(xy, xy, 0.1, skip_self=True).compact()
    assert by_pairs.item.tolist() == [1, 2] and by_pairs.other.tolist() == [2, 1]
    monkeypatch.setattr(neighbours, "CELLS_ABOVE", CELLS)
    assert_same_pairs(within(xy, xy, 0.1, skip_self=True), by_pairs)


def test_empty_batch_with_many_candidates() -> None:
    got = within(np.zeros((0, 65, 2)), np.zeros((0, 65, 2)), 0.5)  # 65 * 65 > 4096
    assert got.compact().item.size == 0


# --- the searches' users: contacts and proximity beams ------------------------------------

RADIUS = DEFAULT_SPEC.radius_m
ARENA = ArenaConfig()


def _crowd(seed: int, batch: int,
           gap: float = 4e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(previous [B, N, 3], proposed [B, N, 2], fixed [B, N]) of robots packed in a corner,
    and headings; previous do not overlap, proposed overlap a lot, fixed ones stay put."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.arange(12), np.arange(9), indexing="ij")
    grid = np.stack([gx.ravel(), gy.ravel()], axis=-1) * (2.0 * RADIUS + gap) + RADIUS
    previous = np.broadcast_to(grid, (batch,) + grid.shape).copy()
    previous += rng.uniform(0.0, 0.3, size=(batch, 1, 2))  # each trial's crowd elsewhere
    fixed = rng.random(previous.shape[:2]) < 0.2
    fixed[:, :5] = False  # (braked robots pushed into a wall together could not separate)
    step = rng.uniform(-0.012, 0.012, size=previous.shape)
    proposed = previous + np.where(fixed[..., None], 0.0, step)
    proposed[:, :5] -= 0.03  # pushed into the walls
    headings = rng.uniform(-np.pi, np.pi, size=previous.shape[:2])
    return previous, proposed, fixed, headings


def _resolve(previous: np.ndarray, proposed: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    return collisions.resolve(previous, proposed, RADIUS, ARENA.width_m, ARENA.height_m,
                              fixed=fixed)


def test_contacts_by_cells_equal_contacts_by_all_pairs(monkeypatch: pytest.MonkeyPatch) -> None:
    previous, proposed, fixed, _ = _crowd(31, 4)
    assert collisions.overlaps(proposed, RADIUS).sum() > 100  # a crowded start
    results = {}
    for name, cells_above in (("cells", CELLS), ("pairs", ALL_PAIRS)):
        monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
        out = _resolve(previous, proposed, fixed)
        results[name] = (out, collisions.overlaps(proposed, RADIUS),
                         collisions.overlaps(out, RADIUS))
    for a, b in zip(results["cells"], results["pairs"]):
        np.testing.assert_array_equal(a, b)
    out = results["cells"][0]
    assert not results["cells"][2].any()  # resolve leaves no overlaps
    moved = np.any(out != previous, axis=(1, 2))
    assert moved.all()  # every trial resolved (none fell back to its previous poses)
    np.testing.assert_array_equal(out[fixed], proposed[fixed])  # fixed robots are not pushed
    assert (out >= RADIUS).all() and (out[..., 0] <= ARENA.width_m - RADIUS).all()


def test_resolve_never_leaves_overlaps(monkeypatch: pytest.MonkeyPatch) -> None:
    fell_back = 0
    for seed in range(6):
        # 1 mm gaps jam some trials (they keep their previous poses), 4 mm gaps do not.
        previous, proposed, fixed, _ = _crowd(100 + seed, 3, gap=1e-3 if seed < 3 else 4e-3)
        if seed % 2:
            fixed[:] = False
        outs = []
        for cells_above in (CELLS, ALL_PAIRS):
            monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
            outs.append(_resolve(previous, proposed, fixed))
            assert not collisions.overlaps(outs[-1], RADIUS).any(), (seed, cells_above)
        np.testing.assert_array_equal(outs[0], outs[1])
        fell_back += int(np.all(outs[0] == previous, axis=(1, 2)).sum())
    assert 0 < fell_back < 18


def test_a_trial_that_cannot_be_resolved_keeps_its_previous_poses() -> None:
    previous, proposed, fixed, _ = _crowd(41, 2)
    fixed[:] = False
    # Trial 1: two braked robots driven onto each other: nothing may push them apart.
    fixed[1, [0, 1]] = True
    proposed[1, 1] = proposed[1, 0] + [RADIUS, 0.0]
    out = _resolve(previous, proposed, fixed)
    np.testing.assert_array_equal(out[1], previous[1])
    assert np.any(out[0] != previous[0]) and not collisions.overlaps(out, RADIUS).any()
    np.testing.assert_array_equal(out[0], _resolve(previous[:1], proposed[:1], fixed[:1])[0])


def test_overlaps_on_known_pairs(monkeypatch: pytest.MonkeyPatch) -> None:
    d = 2.0 * RADIUS
    xy = np.array([[[0.1, 0.1], [0.1 + d - 1e-6, 0.1], [0.5, 0.5], [0.5 + d, 0.5],
                    [0.9, 0.3], [0.9, 0.3]]])
    for cells_above in (CELLS, ALL_PAIRS):
        monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
        assert collisions.overlaps(xy, RADIUS).tolist() == [[True, True, False, False,
                                                             True, True]]


def test_proximity_by_cells_equals_proximity_by_all_pairs(
        monkeypatch: pytest.MonkeyPatch) -> None:
    previous, proposed, fixed, headings = _crowd(53, 4)
    out = _resolve(previous, proposed, fixed)
    poses = np.concatenate([out, headings[..., None]], axis=-1)
    ranges = {}
    for name, cells_above in (("cells", CELLS), ("pairs", ALL_PAIRS)):
        monkeypatch.setattr(neighbours, "CELLS_ABOVE", cells_above)
        ranges[name] = sensors.proximity(poses, DEFAULT_SPEC, ARENA)
    np.testing.assert_array_equal(ranges["cells"], ranges["pairs"])
    seen = np.isfinite(ranges["cells"])
    assert seen.sum() > poses.shape[0] * poses.shape[1]  # crowded: most beams see something
    assert (ranges["cells"][seen] <= DEFAULT_SPEC.proximity_range_m).all()
