"""Tests for tsunami2d.scene.packing: exact counts, no overlaps, containment, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from tsunami2d.core.geometry import distance_to_segments, points_in_polygon
from tsunami2d.scene.packing import count_estimate, fill_polygon

SLACK = 1e-9  # the same relative slack the packer is allowed


def box(w: float, h: float, x0: float = 0.0, y0: float = 0.0) -> NDArray[np.float64]:
    return np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]])


def assert_no_overlaps(x: NDArray[np.float64], y: NDArray[np.float64], r: NDArray[np.float64]):
    pts = np.column_stack((x, y))
    pairs = cKDTree(pts).query_pairs(2.0 * float(r.max()) * (1 + 1e-6), output_type="ndarray")
    assert pairs.shape[0] > 0  # the check must actually compare neighbours
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(x[i] - x[j], y[i] - y[j])
    assert np.all(d >= (r[i] + r[j]) * (1 - SLACK)), float(np.min(d - r[i] - r[j]))


def assert_all_inside(poly, x, y, r, clearance: float = 0.0) -> None:
    pts = np.column_stack((x, y))
    assert np.all(points_in_polygon(pts, poly))
    d = distance_to_segments(pts, poly)
    assert np.all(d >= (r + clearance) * (1 - SLACK)), float(np.min(d - r - clearance))


def assert_sorted_by_y_then_x(x, y) -> None:
    np.testing.assert_array_equal(np.lexsort((x, y)), np.arange(x.size))


# --- square and hex lattices ----------------------------------------------------------


@pytest.mark.parametrize("r", [1.0, 0.01])
def test_square_exact_box_gives_5_by_3(r: float) -> None:
    poly = box(10 * r, 6 * r, x0=3.0, y0=-2.0)
    x, y, rr = fill_polygon(poly, r, "square")
    assert x.size == 15
    # Centres at (x0 + (2i+1) r, y0 + (2j+1) r), sorted by row then column.
    jj, ii = np.divmod(np.arange(15), 5)
    np.testing.assert_allclose(x, 3.0 + (2 * ii + 1) * r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y, -2.0 + (2 * jj + 1) * r, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rr, np.full(15, r))
    assert count_estimate(poly, r, "square") == 15


def test_square_clockwise_polygon_same_result() -> None:
    a = fill_polygon(box(10, 6), 1.0, "square")
    b = fill_polygon(box(10, 6)[::-1], 1.0, "square")
    for u, v in zip(a, b, strict=True):
        np.testing.assert_array_equal(u, v)


def test_hex_large_box_count_and_density() -> None:
    r = 0.05
    side = 100 * r
    poly = box(side, side)
    x, y, rr = fill_polygon(poly, r, "hex")
    # Exact lattice count: rows at y = r + j sqrt(3) r <= side - r, i.e. 57 rows; even
    # rows start at x = r and hold 50 discs, odd rows start at 2r and hold 49.
    n_rows = math.floor((side - 2 * r) / (math.sqrt(3) * r) + 1e-9) + 1
    n_even, n_odd = (n_rows + 1) // 2, n_rows // 2
    assert (n_rows, n_even, n_odd) == (57, 29, 28)
    assert x.size == 50 * n_even + 49 * n_odd == 2822
    # Ideal hex density gives area / (2 sqrt(3) r^2) = 2886.8 discs. The fill loses a
    # boundary strip about one radius wide along a perimeter of 400 r, i.e. ~400 r^2 /
    # (2 sqrt(3) r^2) / 2 ~ 2-3 % of the ideal, so 5 % is a safe bound that still catches
    # a square lattice (which would be 13 % short).
    ideal = side * side / (2 * math.sqrt(3) * r * r)
    assert abs(x.size - ideal) / ideal < 0.05
    assert count_estimate(poly, r, "hex") == round(ideal) == 2887
    # First row sits on the bottom edge; neighbours touch exactly.
    assert float(y.min()) == pytest.approx(r, abs=1e-12)
    d, _ = cKDTree(np.column_stack((x, y))).query(np.column_stack((x, y)), k=2)
    np.testing.assert_allclose(d[:, 1], 2 * r, rtol=1e-12)
    assert_no_overlaps(x, y, rr)
    assert_all_inside(poly, x, y, rr)
    assert_sorted_by_y_then_x(x, y)


def test_hex_rotated_30_degrees() -> None:
    r = 0.1
    poly = box(4.0, 3.0, x0=-1.0, y0=0.5)
    x, y, rr = fill_polygon(poly, r, "hex", angle_deg=30.0)
    assert x.size > 0.8 * count_estimate(poly, r, "hex")
    assert_no_overlaps(x, y, rr)
    assert_all_inside(poly, x, y, rr)
    assert_sorted_by_y_then_x(x, y)
    # Neighbour bonds of a hex lattice rotated by 30 deg point at 30 + 60 k degrees.
    pts = np.column_stack((x, y))
    pairs = cKDTree(pts).query_pairs(2 * r * (1 + 1e-9), output_type="ndarray")
    bond = pts[pairs[:, 1]] - pts[pairs[:, 0]]
    np.testing.assert_allclose(np.hypot(bond[:, 0], bond[:, 1]), 2 * r, rtol=1e-12)
    ang = np.degrees(np.arctan2(bond[:, 1], bond[:, 0])) % 60.0
    np.testing.assert_allclose(ang, 30.0, atol=1e-9)


def test_origin_is_a_lattice_site() -> None:
    r = 0.25
    origin = np.array([1.3, 1.7])
    x, y, _ = fill_polygon(box(5, 5), r, "square", origin=origin, angle_deg=10.0)
    pts = np.column_stack((x, y))
    assert np.min(np.hypot(*(pts - origin).T)) < 1e-12
    # All centres differ from the origin by integer multiples of the rotated 2r steps.
    t = math.radians(10.0)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    steps = (pts - origin) @ rot / (2 * r)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)


def test_clearance_is_respected() -> None:
    poly = box(3.0, 2.0)
    x, y, rr = fill_polygon(poly, 0.1, "hex", clearance=0.05)
    assert_all_inside(poly, x, y, rr, clearance=0.05)
    x0, _, _ = fill_polygon(poly, 0.1, "hex")
    assert x.size < x0.size


# --- concave polygon ------------------------------------------------------------------


@pytest.mark.parametrize("packing", ["square", "hex", "polydisperse"])
def test_concave_l_shape_fill(packing: str) -> None:
    # 2x2 square minus its upper-right unit square; the notch must stay empty.
    poly = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    r = 0.05
    x, y, rr = fill_polygon(poly, r, packing, seed=3)
    assert_no_overlaps(x, y, rr)
    assert_all_inside(poly, x, y, rr)
    in_notch = (x + rr > 1.0) & (y + rr > 1.0)
    assert not np.any(in_notch)
    # All three arms get filled.
    assert np.any((x > 1.0) & (y < 1.0)) and np.any((x < 1.0) & (y > 1.0))
    assert x.size > 0.7 * count_estimate(poly, r, packing)


# --- polydisperse ---------------------------------------------------------------------


def test_polydisperse_radii_range_spread_and_no_overlaps() -> None:
    r, p = 0.05, 0.2
    poly = box(3.0, 2.0)
    x, y, rr = fill_polygon(poly, r, "polydisperse", polydispersity=p, seed=7)
    assert np.all(rr >= r * (1 - p)) and np.all(rr <= r)
    # U[0.8 r, r] has std 0.2 r / sqrt(12) = 0.0577 r; ~700 samples keep it above 0.05 r.
    assert float(np.std(rr)) > 0.05 * r
    assert_no_overlaps(x, y, rr)
    assert_all_inside(poly, x, y, rr)
    assert_sorted_by_y_then_x(x, y)
    # Disordered: centres are jittered off the rows, so (almost) every y is distinct.
    assert np.unique(np.round(y, 12)).size > 0.9 * y.size


def test_polydisperse_default_polydispersity_is_0_2() -> None:
    r = 0.05
    _, _, rr = fill_polygon(box(3.0, 2.0), r, "polydisperse")
    assert float(rr.min()) >= 0.8 * r
    assert float(rr.min()) < 0.82 * r  # the full range is actually used
    _, _, wide = fill_polygon(box(3.0, 2.0), r, "polydisperse", polydispersity=0.5)
    assert float(wide.min()) >= 0.5 * r and float(wide.min()) < 0.55 * r


def test_polydisperse_determinism() -> None:
    poly = box(2.0, 1.0)
    a = fill_polygon(poly, 0.05, "polydisperse", seed=11)
    b = fill_polygon(poly, 0.05, "polydisperse", seed=11)
    c = fill_polygon(poly, 0.05, "polydisperse", seed=12)
    for u, v in zip(a, b, strict=True):
        np.testing.assert_array_equal(u, v)
    assert a[0].size != c[0].size or not np.array_equal(a[2], c[2])


# --- errors ---------------------------------------------------------------------------


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_radius_raises(radius: float) -> None:
    with pytest.raises(ValueError, match="radius"):
        fill_polygon(box(1, 1), radius)
    with pytest.raises(ValueError, match="radius"):
        count_estimate(box(1, 1), radius, "hex")


def test_unknown_packing_raises() -> None:
    with pytest.raises(ValueError, match="unknown packing 'cubic'"):
        fill_polygon(box(1, 1), 0.1, "cubic")
    with pytest.raises(ValueError, match="unknown packing"):
        count_estimate(box(1, 1), 0.1, "cubic")
    # 'random' is a packing, but one that tsunami2d.setup.fill makes (it runs the engine).
    with pytest.raises(ValueError, match="random_fill"):
        fill_polygon(box(1, 1), 0.1, "random")


@pytest.mark.parametrize("p", [-0.1, 0.9, 1.0, float("nan")])
def test_polydispersity_out_of_range_raises(p: float) -> None:
    with pytest.raises(ValueError, match="polydispersity"):
        fill_polygon(box(1, 1), 0.1, "polydisperse", polydispersity=p)


def test_polydispersity_with_monodisperse_packing_raises() -> None:
    with pytest.raises(ValueError, match="only applies to packing='polydisperse'"):
        fill_polygon(box(1, 1), 0.1, "hex", polydispersity=0.3)


def test_bad_polygons_raise() -> None:
    with pytest.raises(ValueError, match="at least 3 corners"):
        fill_polygon([[0, 0], [1, 1]], 0.1)
    with pytest.raises(ValueError, match="zero area"):
        fill_polygon([[0, 0], [1, 1], [2, 2], [3, 3]], 0.1)
    with pytest.raises(ValueError, match="zero area"):
        count_estimate([[0, 0], [1, 0], [2, 0]], 0.1, "hex")


def test_polygon_smaller_than_one_disc_raises() -> None:
    with pytest.raises(ValueError, match=r"smaller than one disc of radius 0\.6.*smaller radius"):
        fill_polygon(box(1, 1), 0.6, "hex")
    # It fits exactly at radius 0.5 (one disc touching all four sides).
    x, y, r = fill_polygon(box(1, 1), 0.5, "square")
    assert (x.size, float(x[0]), float(y[0]), float(r[0])) == (1, 0.5, 0.5, 0.5)


def test_negative_clearance_raises() -> None:
    with pytest.raises(ValueError, match="clearance"):
        fill_polygon(box(1, 1), 0.1, clearance=-0.01)
