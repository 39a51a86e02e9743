"""Neighbour search (tsunami2d.grid.neighbors) against brute force: the lists must be exact."""

from __future__ import annotations

import numpy as np
import pytest

from tsunami2d.dem import contacts
from tsunami2d.grid import neighbors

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

    # The half list has j > i: the fused step relies on it (integrate.scan_step).
    assert np.all(pl.pair_j > rows)

    # The rows kept by the count pass (row_cap at least the longest row) are the same list,
    # entry for entry; with a row_cap below the longest row it falls back to the fill pass.
    longest = int(np.diff(pl.row_start).max())
    for cap in (longest, longest + 2, longest - 1, neighbors.MAX_ROW_CAP + 1):
        again = neighbors.build_pairs(x, y, r, cell_start, grid, skin, row_cap=cap)
        np.testing.assert_array_equal(again.row_start, pl.row_start)
        np.testing.assert_array_equal(again.pair_j, pl.pair_j)
    # ... and so with the arrays not permuted (perm: the full stencil).
    lists = [neighbors.build_pairs(x0, y0, r0, cell_start, grid, skin, perm=perm, row_cap=c)
             for c in (0, longest + 2)]  # fmt: skip
    np.testing.assert_array_equal(lists[0].row_start, lists[1].row_start)
    np.testing.assert_array_equal(lists[0].pair_j, lists[1].pair_j)

    # Chunks: every pair whose second disc is in a later chunk is a cross pair, listed once,
    # in list order per chunk, and found again under the chunk of its second disc.
    for nch in (1, 2, 3, 7):
        ch = neighbors.split_chunks(pl, nch)
        assert ch.bounds[0] == 0 and ch.bounds[-1] == x.size and np.all(np.diff(ch.bounds) >= 0)
        chunk_of = np.searchsorted(ch.bounds, np.arange(x.size), side="right") - 1
        cross = np.flatnonzero(chunk_of[pl.pair_j] > chunk_of[rows])
        np.testing.assert_array_equal(ch.xk, cross)
        np.testing.assert_array_equal(ch.xown, rows[cross])
        for c in range(nch):
            mine = ch.xk[ch.xstart[c] : ch.xstart[c + 1]]
            assert np.all(chunk_of[rows[mine]] == c)
            inc = ch.inc[ch.instart[c] : ch.instart[c + 1]]
            assert np.all(np.diff(inc) > 0)
            np.testing.assert_array_equal(np.sort(ch.xk[inc]),
                                          cross[chunk_of[pl.pair_j[cross]] == c])  # fmt: skip
        if nch == 1:
            assert ch.xk.size == 0
        else:
            assert ch.xk.size > 0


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


def test_shear_history_follows_each_contact_through_a_resort() -> None:
    """After the discs are re-sorted (new index k was old index new_to_old[k]) and the list
    rebuilt with a larger skin, carry_pair_history brings every value back to the same two
    discs, unchanged even where the row owner changed (the shear scalar does not depend on
    which disc owns the row: test_shear_spring_does_not_depend_on_the_row_owner), and gives 0
    to pairs that were not listed before (exact: values are copied, not computed)."""
    box = (0.0, 0.0, 1.0, 0.6)
    x0, y0, r0 = random_discs(4, 400)
    xs, ys, rs, _, cs, grid = sorted_by_cell(x0, y0, r0, 0.003, box)
    old = neighbors.build_pairs(xs, ys, rs, cs, grid, 0.003)
    n = xs.size

    def owner_view(pl: neighbors.PairList, ident: np.ndarray) -> np.ndarray:
        gi = ident[np.repeat(np.arange(n), np.diff(pl.row_start))]
        gj = ident[pl.pair_j]
        lo, hi = np.minimum(gi, gj), np.maximum(gi, gj)
        return (lo * 1000 + hi).astype(np.float64)  # tied to the pair, not to its owner

    stored = owner_view(old, np.arange(n))
    new_to_old = np.random.default_rng(0).permutation(n).astype(np.int64)
    x1, y1, r1 = xs[new_to_old], ys[new_to_old], rs[new_to_old]
    grid1 = neighbors.make_grid(x1, y1, grid.size, box)
    perm1, cs1 = neighbors.cell_order(x1, y1, grid1)
    new = neighbors.build_pairs(x1, y1, r1, cs1, grid1, 0.006, perm=perm1)
    carried = neighbors.carry_pair_history(
        old.row_start, old.pair_j, stored, new_to_old, new.row_start, new.pair_j
    )
    want = owner_view(new, new_to_old)
    old_pairs = set(map(tuple, np.sort(np.stack([np.repeat(np.arange(n), np.diff(
        old.row_start)), old.pair_j], 1), axis=1).tolist()))  # fmt: skip
    rows = np.repeat(np.arange(n), np.diff(new.row_start))
    known = np.array([tuple(sorted((int(new_to_old[a]), int(new_to_old[b])))) in old_pairs
                      for a, b in zip(rows, new.pair_j, strict=True)])  # fmt: skip
    assert known.any() and not known.all()  # some contacts carried, some new
    np.testing.assert_array_equal(carried[known], want[known])
    assert np.all(carried[~known] == 0.0)


def test_element_history_follows_each_disc() -> None:
    """carry_element_history copies each (disc, element) value to the disc's new index."""
    old_start = np.array([0, 2, 2, 3], np.int64)
    old_elem = np.array([0, 1, 1], np.int32)
    old_hist = np.array([5.0, 6.0, 7.0])
    new_to_old = np.array([2, 0, 1], np.int64)  # new 0 was old 2, ...
    start = np.array([0, 2, 3, 3], np.int64)
    elem = np.array([1, 0, 1], np.int32)  # new 0 touches 1 and 0 (0 is new); new 1 touches 1
    out = neighbors.carry_element_history(old_start, old_elem, old_hist, new_to_old, start, elem)
    np.testing.assert_array_equal(out, [7.0, 0.0, 6.0])


def test_shear_spring_does_not_depend_on_the_row_owner() -> None:
    """Two discs pressed together (overlap 0.01 r-sum) and sliding past each other at fixed
    velocities load their shear spring step by step. Half way, the discs swap indices, as a
    re-sort can do, so the other disc owns the pair, and the spring is carried across. The
    force on each disc afterwards must be the force of the run without the swap, to rounding
    (1e-12): the shear scalar is the same seen from either disc. (The carry once flipped its
    sign at such a swap, which reversed the friction force.)"""
    one = np.ones((1, 1))
    laws = contacts.pack_laws(one * 1e5, one * 1e5 * 2 / 7, one * 0.5, one * 0.0, one * 0.0,
                              one * 0.0, np.zeros((1, 1), np.int64), np.zeros((1, 1, 8)),
                              np.zeros((1, 1, 8)))  # fmt: skip
    row_start = np.array([0, 1, 1], np.int64)
    pair_j = np.array([1], np.int32)
    a = {"x": 0.0, "y": 0.0, "vx": 0.0, "vy": -0.1, "om": 0.3}
    b = {"x": 0.99, "y": 0.05, "vx": 0.0, "vy": 0.1, "om": -0.2}

    def steps(first: dict[str, float], second: dict[str, float], hist: np.ndarray,
              n: int) -> np.ndarray:  # fmt: skip
        """n evaluations with ``first`` owning the pair; the force on ``first`` (fx, fy,
        and the shear scalar)."""
        arr = {k: np.array([first[k], second[k]]) for k in first}
        out = [np.zeros(1) for _ in range(3)]
        for _ in range(n):
            contacts.disc_pairs(
                arr["x"], arr["y"], arr["vx"], arr["vy"], arr["om"], np.full(2, 0.5),
                np.ones(2), np.zeros(2, np.int32), row_start, pair_j, laws, 1.0, 1e-4, True,
                False, False, hist, *out, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2),
            )  # fmt: skip
        return np.array([out[0][0], out[1][0], out[2][0]])

    h_ref = np.zeros(1)
    steps(a, b, h_ref, 50)
    f_ref = steps(a, b, h_ref, 50)  # force on a, a owning the pair throughout
    h = np.zeros(1)
    steps(a, b, h, 50)
    h_swapped = neighbors.carry_pair_history(row_start, pair_j, h, np.array([1, 0], np.int64),
                                             row_start, pair_j)  # fmt: skip
    np.testing.assert_array_equal(h_swapped, h)  # copied as it is
    f_b = steps(b, a, h_swapped, 50)  # force on b, b owning the pair now
    assert abs(f_ref[2]) > 1.0  # the spring is loaded (about 10 N here), well below its cap
    np.testing.assert_allclose(-f_b[:2], f_ref[:2], rtol=1e-12)
    assert f_b[2] == pytest.approx(f_ref[2], rel=1e-12)  # the same scalar: the same torques
