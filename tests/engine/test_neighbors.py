"""Neighbour search (tsunami2d.neighbors) against brute force: the lists must be exact."""

from __future__ import annotations

import numpy as np
import pytest

from tsunami2d import contacts, neighbors

N_DISCS = 3000


def random_discs(
    seed: int, n: int = N_DISCS, far: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Polydisperse discs at random positions in a 1 m x 0.6 m box (many overlap), plus three
    stragglers about ``far`` m outside it (far away, they make the grid enlarge its cells)."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.004, 0.012, n)
    x = rng.uniform(0.0, 1.0, n)
    y = rng.uniform(0.0, 0.6, n)
    x[:3] = [-far, 1.0 + far, 0.3]
    y[:3] = [0.2, -far, 0.6 + far]
    return x, y, r


def sorted_by_cell(
    x: np.ndarray, y: np.ndarray, r: np.ndarray, skin: float, box: tuple[float, float, float, float]
) -> tuple[np.ndarray, ...]:
    """What the stepper does at a rebuild: grid, cell order, arrays permuted by it."""
    cell = 2.0 * float(r.max()) + skin
    grid = neighbors.make_grid(x, y, cell, box)
    perm, cell_start = neighbors.cell_order(x, y, grid)
    return x[perm], y[perm], r[perm], perm, cell_start, grid


def brute_force_pairs(x: np.ndarray, y: np.ndarray, r: np.ndarray, skin: float) -> set:
    out: set[tuple[int, int]] = set()
    for i in range(x.size - 1):
        j = np.arange(i + 1, x.size)
        d = np.hypot(x[j] - x[i], y[j] - y[i])
        out.update((i, int(k)) for k in j[d < r[i] + r[j] + skin])
    return out


@pytest.mark.parametrize(("seed", "far"), [(0, 0.5), (1, 50.0)])
def test_build_pairs_equals_brute_force(seed: int, far: float) -> None:
    """Exactly the pairs i < j (in cell order) with distance < ri + rj + skin: compared as
    sets, so no pair is missing, spurious or listed twice (exact: both use the same test).
    With stragglers 50 m away the grid caps its cell count and enlarges the cells."""
    skin = 0.003
    x0, y0, r0 = random_discs(seed, far=far)
    x, y, r, perm, cell_start, grid = sorted_by_cell(x0, y0, r0, skin, (0.0, 0.0, 1.0, 0.6))
    assert (grid.size > 2 * r0.max() + skin) == (far > 1.0)
    assert sorted(perm.tolist()) == list(range(x0.size))
    # Cell order: the cell index never decreases along the sorted arrays.
    cx = np.clip(((x - grid.x0) / grid.size).astype(int), 0, grid.nx - 1)
    cy = np.clip(((y - grid.y0) / grid.size).astype(int), 0, grid.ny - 1)
    assert np.all(np.diff(cy * grid.nx + cx) >= 0)
    assert cell_start[-1] == x.size

    pl = neighbors.build_pairs(x, y, r, cell_start, grid, skin)
    rows = np.repeat(np.arange(x.size), np.diff(pl.row_start))
    got = list(zip(rows.tolist(), pl.pair_j.tolist(), strict=True))
    expected = brute_force_pairs(x, y, r, skin)
    assert len(got) == len(set(got))
    assert set(got) == expected
    d = np.hypot(x[rows] - x[pl.pair_j], y[rows] - y[pl.pair_j])
    assert np.any(d < r[rows] + r[pl.pair_j])  # the test set does contain overlaps

    # The transpose lists, for each disc, exactly the pairs where it is the second member.
    owners = np.repeat(np.arange(x.size), np.diff(pl.trow_start))
    np.testing.assert_array_equal(pl.pair_j[pl.tpair], owners)
    assert sorted(pl.tpair.tolist()) == list(range(pl.pair_j.size))


def test_build_element_candidates_contains_every_close_element() -> None:
    """Every (disc, element) couple whose gap (distance - r, from contacts.element_gaps:
    negative inside the element) is below the skin is a candidate; checked over all couples
    (exact: a missed couple would be a missed contact)."""
    skin = 0.003
    x0, y0, r0 = random_discs(2, 2000)
    rng = np.random.default_rng(5)
    corners = []
    for _ in range(25):  # random convex quads (rotated rectangles) across the box
        cx, cy = rng.uniform(0.0, 1.0), rng.uniform(0.0, 0.6)
        hw, hh, a = rng.uniform(0.01, 0.2), rng.uniform(0.005, 0.05), rng.uniform(0, np.pi)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        quad = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]]) @ rot.T + [cx, cy]
        corners.append(quad)  # counter-clockwise
    corners_a = np.array(corners)
    lo, hi = corners_a.reshape(-1, 2).min(axis=0), corners_a.reshape(-1, 2).max(axis=0)
    x, y, r, _perm, _cs, grid = sorted_by_cell(x0, y0, r0, skin, (*lo, *hi))
    cand = neighbors.build_element_candidates(x, y, r, corners_a, grid, skin)
    listed = set(
        zip(
            np.repeat(np.arange(x.size), np.diff(cand.start)).tolist(),
            cand.elem.tolist(),
            strict=True,
        )
    )
    assert len(listed) == cand.elem.size  # no duplicates

    ci = np.repeat(np.arange(x.size), corners_a.shape[0])
    ce = np.tile(np.arange(corners_a.shape[0]), x.size)
    gap, _qx, _qy = contacts.element_gaps(x, y, r, ci, ce, corners_a)
    close = set(zip(ci[gap < skin].tolist(), ce[gap < skin].tolist(), strict=True))
    assert len(close) > 100 and np.any(gap < 0)  # contacts and overlaps do occur
    assert close <= listed, f"missed couples: {sorted(close - listed)[:10]}"


def test_build_element_candidates_without_elements() -> None:
    x, y, r = random_discs(3, 50)
    grid = neighbors.make_grid(x, y, 0.03, (0.0, 0.0, 1.0, 0.6))
    cand = neighbors.build_element_candidates(x, y, r, np.zeros((0, 4, 2)), grid, 0.003)
    assert cand.start.shape == (51,) and np.all(cand.start == 0) and cand.elem.size == 0


def test_carry_history_moves_values_by_key_and_zeroes_new_keys() -> None:
    """Exact: values are copied, not computed."""
    old_keys = np.array([50, 20, 90, 70], np.int64)
    old_values = np.array([5.0, 2.0, -9.0, 7.0])
    new_keys = np.array([90, 30, 20, 70, 10], np.int64)
    out = neighbors.carry_history(old_keys, old_values, new_keys)
    np.testing.assert_array_equal(out, [-9.0, 0.0, 2.0, 7.0, 0.0])
    assert (
        neighbors.carry_history(np.zeros(0, np.int64), np.zeros(0), new_keys).tolist() == [0.0] * 5
    )
    assert neighbors.carry_history(old_keys, old_values, np.zeros(0, np.int64)).size == 0


def test_pair_keys_follow_the_discs_through_a_resort() -> None:
    """A contact's key (smaller gid, larger gid) does not depend on the order of the arrays, and
    its sign says whether the row owner is the smaller gid. The stepper stores the shear spring
    oriented from the row owner; after re-sorting the discs, carry_history on the keys (with
    the sign applied on both sides, as Stepper._rebuild does) brings each value back to the same
    two discs, re-oriented to the new row owner (exact)."""
    skin = 0.003
    box = (0.0, 0.0, 1.0, 0.6)
    x0, y0, r0 = random_discs(4, 400)
    n = x0.size

    def lists(
        x: np.ndarray, y: np.ndarray, r: np.ndarray, gid: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        xs, ys, rs, perm, cs, grid = sorted_by_cell(x, y, r, skin, box)
        g = gid[perm]
        pl = neighbors.build_pairs(xs, ys, rs, cs, grid, skin)
        keys, sign = neighbors.pair_keys(pl.row_start, pl.pair_j, g, n)
        rows = np.repeat(np.arange(n), np.diff(pl.row_start))
        return keys, sign, g[rows], g[pl.pair_j], perm

    keys, sign, gi, gj, perm = lists(x0, y0, r0, np.arange(n))
    lo, hi = np.minimum(gi, gj), np.maximum(gi, gj)
    np.testing.assert_array_equal(keys, lo * n + hi)
    np.testing.assert_array_equal(sign, np.where(gi < gj, 1.0, -1.0))

    def physical(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return (lo * 1000 + hi).astype(float)  # any value tied to the pair, smaller gid first

    stored = physical(lo, hi) * sign  # as the row owner sees it

    # The same discs handed over in another order (as after they moved), then re-sorted.
    shuffle = np.random.default_rng(0).permutation(n)
    keys2, sign2, gi2, gj2, _ = lists(x0[shuffle], y0[shuffle], r0[shuffle], shuffle)
    assert set(keys2.tolist()) == set(keys.tolist())
    old_sign = dict(zip(keys.tolist(), sign.tolist(), strict=True))
    assert any(old_sign[k] != s for k, s in zip(keys2.tolist(), sign2.tolist(), strict=True))
    carried = neighbors.carry_history(keys, stored * sign, keys2) * sign2
    lo2, hi2 = np.minimum(gi2, gj2), np.maximum(gi2, gj2)
    np.testing.assert_array_equal(carried, physical(lo2, hi2) * sign2)
