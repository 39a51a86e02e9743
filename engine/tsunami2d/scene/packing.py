"""Filling a polygon with non-overlapping discs on a (possibly rotated) lattice.

Contract
--------
* Pure numpy and deterministic: the same arguments (including ``seed``) always give
  bit-identical output; the only randomness comes from ``numpy.random.default_rng(seed)``.
* Lengths (``radius``, ``clearance``, coordinates) are in the caller's unit; angles in
  degrees.
* The polygon may be any simple polygon (concave allowed) in either orientation.
* Every returned disc lies entirely inside the polygon: its centre is inside and its
  distance to the boundary is at least ``r_i + clearance`` (up to a relative slack of
  ``1e-9``). No two returned discs overlap (their centre distance is at least
  ``r_i + r_j``): every disc stays inside the circle of radius ``radius`` about its own
  lattice site, and lattice sites are at least ``2 * radius`` apart.
* Output discs are sorted by ``(y, x)``.
* Bad input raises :class:`ValueError` with a message naming the offending argument.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tsunami2d.core.geometry import (
    as_polygon,
    distance_to_segments,
    points_in_polygon,
    polygon_area,
)

__all__ = ["PACKINGS", "count_estimate", "fill_polygon"]

FloatArray = NDArray[np.float64]

PACKINGS = ("square", "hex", "polydisperse", "random")
DEFAULT_POLYDISPERSITY = 0.2
#: Area fraction of the "random" fill's overlapping start (tsunami2d.setup.fill), a little above
#: random close packing (0.84).
RANDOM_START_FRACTION = 0.85


def random_start_ratio(p: float) -> float:
    """The "random" fill's largest radius over its start sites' half spacing, for radii
    uniform in [r (1 - p), r] at area fraction RANDOM_START_FRACTION."""
    mean_r2 = 1.0 - p + p * p / 3.0
    return math.sqrt(RANDOM_START_FRACTION * 2.0 * math.sqrt(3.0) / (math.pi * mean_r2))


MAX_POLYDISPERSITY = 0.9
_REL_SLACK = 1e-9


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"radius must be a finite length > 0, got {radius!r}")
    return r


def _check_packing(packing: str) -> str:
    if packing not in PACKINGS:
        raise ValueError(f"unknown packing {packing!r}; expected one of {', '.join(PACKINGS)}")
    return packing


def _check_polygon(polygon: ArrayLike) -> tuple[FloatArray, float]:
    poly = as_polygon(polygon)
    area = abs(polygon_area(poly))
    span = float(np.max(np.ptp(poly, axis=0)))
    # Zero area relative to the polygon's own size (collinear corners, repeated points).
    if not area > 1e-12 * span * span:
        raise ValueError("polygon has zero area (its corners are collinear or repeated)")
    return poly, area


def _area_per_disc(radius: float, packing: str) -> float:
    # Area of one lattice cell: square 2r x 2r; hex (and polydisperse, which uses the
    # hex sites) 2r x sqrt(3) r.
    if packing == "square":
        return 4.0 * radius * radius
    if packing == "random":  # one disc per start site (tsunami2d.setup.fill)
        radius = radius / random_start_ratio(DEFAULT_POLYDISPERSITY)
    return 2.0 * math.sqrt(3.0) * radius * radius


def count_estimate(polygon: ArrayLike, radius: float, packing: str = "hex") -> int:
    """Cheap estimate of how many discs :func:`fill_polygon` places: area / area per disc.

    ``radius`` is in the polygon's length unit. Ignores the boundary strip that the real
    fill loses, so it over-estimates by roughly ``perimeter * radius / area_per_disc``.
    Raises ``ValueError`` for the same bad inputs as :func:`fill_polygon`.
    """
    r = _check_radius(radius)
    _check_packing(packing)
    _, area = _check_polygon(polygon)
    return int(round(area / _area_per_disc(r, packing)))


def _lattice_sites(
    lo: FloatArray, hi: FloatArray, radius: float, packing: str
) -> tuple[FloatArray, FloatArray]:
    """Lattice-frame site coordinates covering the box ``[lo, hi]`` (plus one radius)."""
    dx = 2.0 * radius
    dy = dx if packing == "square" else math.sqrt(3.0) * radius
    j = np.arange(math.floor(lo[1] / dy) - 1, math.ceil(hi[1] / dy) + 2)
    i = np.arange(math.floor(lo[0] / dx) - 1, math.ceil(hi[0] / dx) + 2)
    ii, jj = np.meshgrid(i, j)
    u = ii.astype(np.float64) * dx
    if packing != "square":
        u = u + (jj % 2) * radius  # odd rows shifted by one radius (works for negative j)
    v = jj.astype(np.float64) * dy
    u, v = u.ravel(), v.ravel()
    # Sites farther than one radius outside the box cannot hold a disc inside the polygon.
    keep = (u >= lo[0] - radius) & (u <= hi[0] + radius)
    keep &= (v >= lo[1] - radius) & (v <= hi[1] + radius)
    return u[keep], v[keep]


def fill_polygon(
    polygon: ArrayLike,
    radius: float,
    packing: str = "hex",
    *,
    polydispersity: float = 0.0,
    seed: int = 0,
    angle_deg: float = 0.0,
    origin: ArrayLike | None = None,
    clearance: float = 0.0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Fill ``polygon`` with non-overlapping discs and return ``(x, y, r)``.

    Parameters
    ----------
    polygon
        ``(n, 2)`` corners of a simple polygon (concave allowed, either orientation), in
        the caller's length unit.
    radius
        Disc radius (length, > 0). For ``"polydisperse"`` it is the *largest* radius and
        sets the lattice spacing.
    packing
        ``"square"``: sites on a ``2 radius`` square grid. ``"hex"``: rows of sites
        ``2 radius`` apart along the lattice x axis, rows ``sqrt(3) radius`` apart, odd
        rows shifted by ``radius`` (densest packing). ``"polydisperse"``: the hex sites,
        each disc with radius ``r_i ~ U[radius (1 - p), radius]`` and its centre jittered
        uniformly inside the circle of radius ``radius - r_i`` about its site, giving a
        disordered packing that still has no overlaps.
    polydispersity
        ``p`` in ``[0, 0.9)``, dimensionless; only meaningful with ``"polydisperse"``,
        where 0 selects the default 0.2. A non-zero value with another packing is an error.
    seed
        Seed for ``numpy.random.default_rng`` (used by ``"polydisperse"`` only).
    angle_deg
        Counter-clockwise rotation of the lattice about ``origin``, in degrees (e.g. to
        align rows with a slope).
    origin
        ``(2,)`` world position of one lattice site. Default: the lower-left corner of the
        polygon's bounding box offset by ``(radius, radius)``, so that with
        ``angle_deg=0`` the first row sits on the bounding box's bottom edge.
    clearance
        Extra gap (length, >= 0) required between each disc and the polygon boundary.

    Returns
    -------
    x, y, r
        float64 arrays of equal length: disc centres and radii, sorted by ``(y, x)``.

    Raises
    ------
    ValueError
        For ``radius <= 0``, an unknown packing, polydispersity out of range, a negative
        clearance, a polygon with fewer than 3 corners or zero area, or a polygon that
        cannot hold a single disc.
    """
    r0 = _check_radius(radius)
    _check_packing(packing)
    if packing == "random":
        raise ValueError("the 'random' fill is made by tsunami2d.setup.fill.random_fill")
    p = float(polydispersity)
    if not (math.isfinite(p) and 0.0 <= p < MAX_POLYDISPERSITY):
        raise ValueError(
            f"polydispersity must be in [0, {MAX_POLYDISPERSITY}), got {polydispersity!r}"
        )
    if packing != "polydisperse" and p != 0.0:
        raise ValueError(
            f"polydispersity={p} only applies to packing='polydisperse', not {packing!r}"
        )
    if packing == "polydisperse" and p == 0.0:
        p = DEFAULT_POLYDISPERSITY
    gap = float(clearance)
    if not (math.isfinite(gap) and gap >= 0.0):
        raise ValueError(f"clearance must be a finite length >= 0, got {clearance!r}")
    theta = math.radians(float(angle_deg))
    if not math.isfinite(theta):
        raise ValueError(f"angle_deg must be finite, got {angle_deg!r}")
    poly, _ = _check_polygon(polygon)

    if origin is None:
        o = poly.min(axis=0) + r0
    else:
        o = np.asarray(origin, dtype=np.float64).reshape(-1)
        if o.shape != (2,) or not np.all(np.isfinite(o)):
            raise ValueError(f"origin must be a finite (x, y) pair, got {origin!r}")

    # Work in the lattice frame (origin at a site, rows along u) so the site generation
    # is a plain grid; rotate back to world coordinates afterwards.
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])  # lattice -> world
    local = (poly - o) @ rot  # world -> lattice, i.e. rot.T applied to each row
    u, v = _lattice_sites(local.min(axis=0), local.max(axis=0), r0, packing)

    if packing == "polydisperse":
        rng = np.random.default_rng(seed)
        r = rng.uniform(r0 * (1.0 - p), r0, size=u.size)
        # Uniform in a disc: sqrt of a uniform variate for the radial distance. Keeping
        # |offset| + r_i <= radius keeps each disc inside its site's circle, and those
        # circles are disjoint (sites >= 2 radius apart), hence no overlaps.
        rho = (r0 - r) * np.sqrt(rng.uniform(0.0, 1.0, size=u.size))
        phi = rng.uniform(0.0, 2.0 * math.pi, size=u.size)
        u = u + rho * np.cos(phi)
        v = v + rho * np.sin(phi)
    else:
        r = np.full(u.size, r0)

    centres = np.column_stack((u, v)) @ rot.T + o
    inside = points_in_polygon(centres, poly)
    centres, r = centres[inside], r[inside]
    # Only the inside candidates pay for the (costlier) boundary-distance test.
    dist = distance_to_segments(centres, poly)
    fits = dist >= (r + gap) * (1.0 - _REL_SLACK)
    centres, r = centres[fits], r[fits]

    if r.size == 0:
        raise ValueError(
            f"polygon is smaller than one disc of radius {r0:g}"
            + (f" with clearance {gap:g}" if gap > 0.0 else "")
            + f" (no {packing} lattice site fits inside it); use a smaller radius"
        )
    x, y = centres[:, 0], centres[:, 1]
    order = np.lexsort((x, y))  # primary key y, then x
    return (
        np.ascontiguousarray(x[order]),
        np.ascontiguousarray(y[order]),
        np.ascontiguousarray(r[order]),
    )
