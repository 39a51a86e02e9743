"""Planar polygon helpers used by scene validation and scene setup.

Contract
--------
* Pure numpy, no numba, no global state; every function is deterministic.
* A polygon is an ``(n, 2)`` array-like of corner coordinates, ``n >= 3``, given in
  either orientation, *without* repeating the first corner at the end. Coordinates are
  in the caller's length unit and every returned length or area is in that same unit
  (or its square).
* Inputs are never modified; functions that return a polygon return a new float64 array.
* Point queries are vectorised over the points and loop only over the polygon edges,
  so memory stays ``O(m)`` for ``m`` points regardless of the number of edges.
* Points lying *exactly* on a boundary may be classified either way by
  :func:`points_in_polygon`; callers that care use :func:`distance_to_segments`.
* Malformed input (wrong shape, too few corners, non-finite values) raises
  :class:`ValueError`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_polygon",
    "convex_polygons_overlap",
    "distance_to_segments",
    "is_convex",
    "orient_ccw",
    "points_in_polygon",
    "polygon_area",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def as_polygon(poly: ArrayLike, *, name: str = "polygon") -> FloatArray:
    """Validate ``poly`` and return it as a new ``(n, 2)`` float64 array.

    Raises ``ValueError`` if the shape is not ``(n, 2)`` with ``n >= 3`` or if any
    coordinate is not finite. ``name`` is used in the error message.
    """
    arr = np.array(poly, dtype=np.float64)  # copy: callers may not expect aliasing
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be an (n, 2) array of corners, got shape {arr.shape}")
    if arr.shape[0] < 3:
        raise ValueError(f"{name} needs at least 3 corners, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite coordinates")
    return arr


def _as_points(points: ArrayLike) -> FloatArray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (2,):
        arr = arr.reshape(1, 2)  # accept a single point for convenience
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"points must be an (m, 2) array, got shape {arr.shape}")
    return arr


def polygon_area(poly: ArrayLike) -> float:
    """Signed area of a simple polygon, in the square of the caller's length unit.

    Positive when the corners run counter-clockwise, negative when clockwise
    (shoelace formula).
    """
    p = as_polygon(poly)
    # Shift to the first corner before the cross products: the shoelace sum then
    # does not lose precision for polygons far from the coordinate origin.
    q = p - p[0]
    x, y = q[:, 0], q[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def orient_ccw(poly: ArrayLike) -> FloatArray:
    """Return a counter-clockwise copy of ``poly`` (``(n, 2)`` float64).

    A clockwise polygon is reversed; a counter-clockwise (or zero-area) one is copied.
    """
    p = as_polygon(poly)
    if polygon_area(p) < 0.0:
        return np.ascontiguousarray(p[::-1])
    return p


def is_convex(poly: ArrayLike, tol: float = 1e-12) -> bool:
    """True if ``poly`` is a strictly convex, non-degenerate polygon.

    ``tol`` is dimensionless: the sine of every turning angle between consecutive
    edges must exceed ``tol`` in magnitude, all with the same sign. Hence zero-length
    edges, collinear consecutive corners, zero area, self-intersecting ("bow-tie")
    quads and star polygons (which wind more than once) all give False. Either
    orientation is accepted.
    """
    p = as_polygon(poly)
    e = np.roll(p, -1, axis=0) - p  # edge i runs from corner i to corner i+1
    length = np.hypot(e[:, 0], e[:, 1])
    if np.any(length <= 0.0):
        return False
    e_next = np.roll(e, -1, axis=0)
    cross = e[:, 0] * e_next[:, 1] - e[:, 1] * e_next[:, 0]
    dot = np.sum(e * e_next, axis=1)
    sine = cross / (length * np.roll(length, -1))
    if not (np.all(sine > tol) or np.all(sine < -tol)):
        return False
    # Same-sign turns are not enough: a pentagram turns the same way at every corner
    # but winds twice. A convex polygon's exterior angles sum to exactly 2*pi.
    total_turn = float(np.sum(np.arctan2(cross, dot)))
    return abs(abs(total_turn) - 2.0 * np.pi) < 1e-6


def points_in_polygon(points: ArrayLike, poly: ArrayLike) -> BoolArray:
    """Even-odd point-in-polygon test for any simple polygon (concave allowed).

    ``points`` is ``(m, 2)`` (or a single ``(2,)`` point), ``poly`` is ``(n, 2)``, both in
    the same length unit. Returns a bool array of shape ``(m,)``. Points exactly on an
    edge may be reported either way.
    """
    pts = _as_points(points)
    p = as_polygon(poly)
    px, py = pts[:, 0], pts[:, 1]
    inside = np.zeros(pts.shape[0], dtype=bool)
    x0, y0 = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    for i in range(p.shape[0]):
        xa, ya, xb, yb = x0[i], y0[i], x1[i], y1[i]
        if ya == yb:
            continue  # a horizontal edge never crosses a horizontal ray
        # Half-open rule (ya <= py < yb or yb <= py < ya) so a ray through a shared
        # corner is counted exactly once.
        straddles = (ya > py) != (yb > py)
        x_cross = xa + (py - ya) * (xb - xa) / (yb - ya)
        inside ^= straddles & (px < x_cross)
    return inside


def distance_to_segments(points: ArrayLike, poly: ArrayLike, closed: bool = True) -> FloatArray:
    """Minimum Euclidean distance from each point to the edges of ``poly``.

    ``points`` is ``(m, 2)`` (or a single ``(2,)`` point); ``poly`` is ``(n, 2)`` with
    ``n >= 2`` when ``closed`` is False (a polyline) and ``n >= 3`` otherwise. With
    ``closed=True`` the edge from the last corner back to the first is included.
    Returns an ``(m,)`` float64 array in the caller's length unit (unsigned: inside and
    outside points alike get a non-negative distance).
    """
    pts = _as_points(points)
    p = np.asarray(poly, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < (3 if closed else 2):
        raise ValueError(
            f"poly must be an (n, 2) array with n >= {3 if closed else 2}, got shape {p.shape}"
        )
    if closed:
        a, b = p, np.roll(p, -1, axis=0)
    else:
        a, b = p[:-1], p[1:]
    best_sq = np.full(pts.shape[0], np.inf)
    for i in range(a.shape[0]):
        ab = b[i] - a[i]
        ap = pts - a[i]
        ab_sq = float(ab @ ab)
        if ab_sq > 0.0:
            # Parameter of the closest point on the infinite line, clamped to the segment.
            t = np.clip((ap @ ab) / ab_sq, 0.0, 1.0)
            d = ap - t[:, None] * ab
        else:
            d = ap  # zero-length edge: distance to the corner itself
        np.minimum(best_sq, np.einsum("ij,ij->i", d, d), out=best_sq)
    return np.sqrt(best_sq)


def _edge_normals(p: FloatArray) -> FloatArray:
    e = np.roll(p, -1, axis=0) - p
    n = np.column_stack((-e[:, 1], e[:, 0]))
    length = np.hypot(n[:, 0], n[:, 1])
    keep = length > 0.0  # zero-length edges define no axis
    out: FloatArray = n[keep] / length[keep, None]
    return out


def convex_polygons_overlap(a: ArrayLike, b: ArrayLike, tol: float = 0.0) -> bool:
    """True when the interiors of convex polygons ``a`` and ``b`` overlap by more than ``tol``.

    Separating-axis test: both polygons are projected on the unit edge normals of both;
    the penetration depth on an axis is the length of the overlap of the two projected
    intervals, and the polygons count as overlapping only when the *smallest* depth over
    all axes exceeds ``tol`` (a length in the caller's unit, ``>= 0``). Polygons that only
    share an edge or a corner (depth 0), or that overlap by no more than ``tol``, give
    False. Both inputs must be convex (not checked here; see :func:`is_convex`); either
    orientation is accepted.
    """
    if tol < 0.0 or not np.isfinite(tol):
        raise ValueError(f"tol must be a finite length >= 0, got {tol}")
    pa = as_polygon(a, name="a")
    pb = as_polygon(b, name="b")
    axes = np.vstack((_edge_normals(pa), _edge_normals(pb)))
    if axes.shape[0] == 0:
        return False
    proj_a = pa @ axes.T  # (n_a, n_axes)
    proj_b = pb @ axes.T
    depth = np.minimum(proj_a.max(axis=0), proj_b.max(axis=0)) - np.maximum(
        proj_a.min(axis=0), proj_b.min(axis=0)
    )
    return bool(depth.min() > tol)


def top_edges(poly: FloatArray, level: float) -> list[tuple[int, float, float]]:
    """(k, x_left, x_right) of each edge k (from corner k to k + 1) of the CCW polygon
    ``poly`` lying on y = ``level`` (a top edge of a water polygon is its still-water level;
    lengths in the polygon's unit). In a CCW polygon a top edge runs right to left."""
    tol = 1e-9 * float(np.ptp(poly, axis=0).max())
    n = poly.shape[0]
    out = []
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        if abs(a[1] - level) <= tol and abs(b[1] - level) <= tol and b[0] < a[0]:
            out.append((k, float(b[0]), float(a[0])))
    return out


def polygon_width(corners: np.ndarray) -> float:
    """Smallest width of a convex polygon (its corners in order): over its edges, the largest
    distance of a corner from the edge's line (a convex polygon's minimum width is attained
    perpendicular to one of its edges)."""
    n = corners.shape[0]
    best = math.inf
    for k in range(n):
        a, b = corners[k], corners[(k + 1) % n]
        ex, ey = b - a
        length = math.hypot(ex, ey)
        if length == 0.0:
            continue
        d = np.abs((corners[:, 0] - a[0]) * ey - (corners[:, 1] - a[1]) * ex) / length
        best = min(best, float(d.max()))
    return best
