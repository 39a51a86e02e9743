"""Tests for tsunami2d.core.geometry against exact, hand-computed results."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsunami2d.core.geometry import (
    convex_polygons_overlap,
    distance_to_segments,
    is_convex,
    orient_ccw,
    points_in_polygon,
    polygon_area,
)

UNIT_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
# Concave L: the 2x2 square minus its upper-right unit square.
L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)


# --- area and orientation -------------------------------------------------------------


def test_area_unit_square_ccw_and_cw() -> None:
    assert polygon_area(UNIT_SQUARE) == 1.0
    assert polygon_area(UNIT_SQUARE[::-1]) == -1.0


def test_area_triangle_and_concave() -> None:
    # Right triangle with legs 3 and 4: area 6.
    assert polygon_area([[0, 0], [3, 0], [0, 4]]) == 6.0
    assert polygon_area(L_SHAPE) == 3.0


def test_area_far_from_origin_is_exact() -> None:
    # Shoelace on raw coordinates of ~1e8 would lose the unit area to cancellation.
    assert polygon_area(UNIT_SQUARE + 1e8) == 1.0


def test_orient_ccw_reverses_only_clockwise() -> None:
    cw = UNIT_SQUARE[::-1].copy()
    out = orient_ccw(cw)
    assert polygon_area(out) == 1.0
    np.testing.assert_array_equal(out, UNIT_SQUARE)
    np.testing.assert_array_equal(cw, UNIT_SQUARE[::-1])  # input untouched
    same = orient_ccw(UNIT_SQUARE)
    np.testing.assert_array_equal(same, UNIT_SQUARE)
    assert same is not UNIT_SQUARE


def test_bad_polygon_shapes_raise() -> None:
    with pytest.raises(ValueError, match="at least 3"):
        polygon_area([[0, 0], [1, 0]])
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        polygon_area([0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="non-finite"):
        polygon_area([[0, 0], [1, 0], [np.nan, 1]])


# --- convexity ------------------------------------------------------------------------


def test_convex_square_both_orientations() -> None:
    assert is_convex(UNIT_SQUARE)
    assert is_convex(UNIT_SQUARE[::-1])


def test_bow_tie_is_not_convex() -> None:
    assert not is_convex([[0, 0], [1, 1], [1, 0], [0, 1]])


def test_degenerate_quads_are_not_convex() -> None:
    # Collinear consecutive corners (a square with a midpoint on its bottom edge).
    assert not is_convex([[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]])
    # Zero area: all corners on a line.
    assert not is_convex([[0, 0], [1, 0], [2, 0], [3, 0]])
    # Repeated corner (zero-length edge).
    assert not is_convex([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1]])


def test_concave_dart_is_not_convex() -> None:
    assert not is_convex([[0, 0], [2, 1], [0, 2], [0.5, 1]])


def test_pentagram_is_not_convex() -> None:
    # Same turn direction at every corner, but it winds twice.
    k = np.arange(5) * 2
    star = np.column_stack((np.cos(k * 2 * np.pi / 5), np.sin(k * 2 * np.pi / 5)))
    assert not is_convex(star)
    regular = np.column_stack((np.cos(k / 2 * 2 * np.pi / 5), np.sin(k / 2 * 2 * np.pi / 5)))
    assert is_convex(regular)


# --- point in polygon -----------------------------------------------------------------


def test_points_in_concave_l_shape() -> None:
    pts = np.array(
        [
            [0.5, 0.5],  # lower-left cell: inside
            [1.5, 0.5],  # lower-right cell: inside
            [0.5, 1.5],  # upper-left cell: inside
            [1.5, 1.5],  # the notch: outside
            [2.5, 0.5],  # right of the shape: outside
            [-0.1, 1.0],  # left of the shape: outside
            [0.5, 1.0],  # ray through the reflex corner's row, inside
            [1.5, 1.0 + 1e-12],  # just above the notch floor: outside
        ]
    )
    expected = np.array([True, True, True, False, False, False, True, False])
    np.testing.assert_array_equal(points_in_polygon(pts, L_SHAPE), expected)
    # Orientation must not matter.
    np.testing.assert_array_equal(points_in_polygon(pts, L_SHAPE[::-1]), expected)


def test_points_in_polygon_ray_through_corner_counted_once() -> None:
    # Diamond: a horizontal ray from any point at y = 0 passes exactly through the
    # left and/or right corner, which must be counted once, not twice or zero times.
    diamond = np.array([[0, -1], [1, 0], [0, 1], [-1, 0]], dtype=float)
    pts = np.array([[0.0, 0.0], [-2.0, 0.0], [0.5, 0.0], [2.0, 0.0]])
    np.testing.assert_array_equal(points_in_polygon(pts, diamond), [True, False, True, False])


def test_points_in_polygon_single_point_and_shape() -> None:
    out = points_in_polygon([0.5, 0.5], UNIT_SQUARE)
    assert out.shape == (1,) and out.dtype == np.bool_ and bool(out[0])


# --- distance to boundary -------------------------------------------------------------


def test_distance_to_square_boundary_exact() -> None:
    pts = np.array(
        [
            [0.5, 0.5],  # centre: 0.5 to every edge
            [0.25, 0.5],  # nearest the left edge
            [0.5, 0.9],  # nearest the top edge
            [2.0, 0.5],  # outside, facing the right edge
            [4.0, 5.0],  # outside, nearest the corner (1, 1): 3-4-5 triangle
            [1.0, 0.3],  # on the boundary
        ]
    )
    d = distance_to_segments(pts, UNIT_SQUARE)
    np.testing.assert_allclose(d, [0.5, 0.25, 0.1, 1.0, 5.0, 0.0], rtol=0, atol=1e-15)


def test_distance_open_polyline_skips_closing_edge() -> None:
    # Without the closing edge (0,1)->(0,0) the point (-0.5, 0.5) is nearest the
    # corner (0, 0) or (0, 1), both at sqrt(0.5).
    pt = np.array([[-0.5, 0.5]])
    assert distance_to_segments(pt, UNIT_SQUARE, closed=True)[0] == 0.5
    assert distance_to_segments(pt, UNIT_SQUARE, closed=False)[0] == pytest.approx(
        math.sqrt(0.5), abs=1e-15
    )


# --- convex overlap -------------------------------------------------------------------


def test_squares_sharing_an_edge_do_not_overlap() -> None:
    assert not convex_polygons_overlap(UNIT_SQUARE, UNIT_SQUARE + [1.0, 0.0], tol=0.0)


def test_squares_sharing_a_corner_do_not_overlap() -> None:
    assert not convex_polygons_overlap(UNIT_SQUARE, UNIT_SQUARE + [1.0, 1.0], tol=0.0)


def test_squares_offset_by_half_overlap() -> None:
    assert convex_polygons_overlap(UNIT_SQUARE, UNIT_SQUARE + [0.5, 0.0], tol=1e-9)
    assert convex_polygons_overlap(UNIT_SQUARE, UNIT_SQUARE + [0.5, 0.5], tol=0.49)
    # Penetration depth is exactly 0.5, so a tolerance of 0.5 is not exceeded.
    assert not convex_polygons_overlap(UNIT_SQUARE, UNIT_SQUARE + [0.5, 0.5], tol=0.5)


def test_tiny_overlap_below_tol_is_ignored() -> None:
    b = UNIT_SQUARE + [1.0 - 1e-10, 0.0]
    assert not convex_polygons_overlap(UNIT_SQUARE, b, tol=1e-9)
    assert convex_polygons_overlap(UNIT_SQUARE, b, tol=0.0)


def test_separated_by_a_diagonal_axis_only() -> None:
    # The bounding boxes overlap, but the triangle's hypotenuse normal separates them.
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    square = UNIT_SQUARE * 0.3 + [0.6, 0.6]
    assert not convex_polygons_overlap(tri, square, tol=0.0)
    assert convex_polygons_overlap(tri, UNIT_SQUARE * 0.3 + [0.3, 0.3], tol=0.0)


def test_overlap_orientation_independent_and_contained() -> None:
    small = UNIT_SQUARE * 0.2 + 0.4  # strictly inside the unit square
    assert convex_polygons_overlap(UNIT_SQUARE[::-1], small, tol=0.1)
    assert convex_polygons_overlap(small, UNIT_SQUARE[::-1], tol=0.1)


def test_overlap_negative_tol_raises() -> None:
    with pytest.raises(ValueError, match="tol"):
        convex_polygons_overlap(UNIT_SQUARE, UNIT_SQUARE, tol=-1.0)


def test_polygon_width_is_the_smallest_caliper_width() -> None:
    """A 2 x 0.5 rectangle is 0.5 wide whichever way it is turned; a right triangle with legs
    3 and 4 is 2.4 wide (its height over the hypotenuse, 3 x 4 / 5)."""
    from tsunami2d.core.geometry import polygon_width

    rect = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.5], [0.0, 0.5]])
    c, s = np.cos(0.3), np.sin(0.3)
    turned = rect @ np.array([[c, s], [-s, c]])
    assert abs(polygon_width(rect) - 0.5) < 1e-12
    assert abs(polygon_width(turned) - 0.5) < 1e-12
    tri = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    assert abs(polygon_width(tri) - 2.4) < 1e-12
