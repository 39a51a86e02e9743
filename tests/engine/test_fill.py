"""The "random" fill (tsunami2d.fill): jammed without gravity, no overlaps, deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from tsunami2d.fill import MAX_SHRINK, area_fraction, random_fill
from tsunami2d.geometry import distance_to_segments, points_in_polygon
from tsunami2d.scene.packing import count_estimate

# A concave L-shaped pool, 2 m x 1.5 m.
POOL = [[0.0, 0.0], [2.0, 0.0], [2.0, 0.6], [0.8, 0.6], [0.8, 1.5], [0.0, 1.5]]


def pairs_min_gap(x: np.ndarray, y: np.ndarray, r: np.ndarray) -> float:
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    gap = d - (r[:, None] + r[None, :])
    np.fill_diagonal(gap, np.inf)
    return float(gap.min())


def test_random_fill_is_dense_inside_and_free_of_overlaps() -> None:
    """Every disc inside the pool at least r + clearance from its edges, no two overlapping,
    radii within [r (1 - p) (1 - MAX_SHRINK), r], area fraction of a jammed disordered
    packing (0.74-0.86; random close packing of 2D polydisperse discs is about 0.84, less the
    looser layer along the walls: 0.77 measured in this small pool), and about as many discs
    as count_estimate says (10 %)."""
    r0, gap = 0.05, 0.01
    x, y, r = random_fill(POOL, r0, seed=3, clearance=gap)
    pts = np.column_stack((x, y))
    assert points_in_polygon(pts, POOL).all()
    assert np.all(distance_to_segments(pts, POOL) >= r + gap - 1e-12)
    assert pairs_min_gap(x, y, r) >= 0.0
    assert r.max() <= r0 and r.min() >= r0 * 0.8 * (1 - MAX_SHRINK)
    x, y, r = random_fill(POOL, r0, seed=3)
    assert pairs_min_gap(x, y, r) >= 0.0
    assert 0.74 < area_fraction(POOL, r) < 0.86
    assert x.size == pytest.approx(count_estimate(POOL, r0, "random"), rel=0.1)


def test_random_fill_is_deterministic_and_seeded() -> None:
    a = random_fill(POOL, 0.08, seed=1)
    b = random_fill(POOL, 0.08, seed=1)
    c = random_fill(POOL, 0.08, seed=2)
    for u, v in zip(a, b, strict=True):
        assert np.array_equal(u, v)
    assert a[0].size != c[0].size or not np.array_equal(a[0], c[0])
