"""The "random" fill: a dense, disordered disc packing jammed in its polygon without gravity.

Why: disc water passes the hydrostatic thrust to a wall only if its packing is disordered and
nearly free of stress when gravity comes on (a lattice passes a third; a loose fill settles by
a third of its depth and locks in the active state). This fill is made the way such packings
are made in the laboratory of numerics: discs with radii uniform in [r (1 - p), r] are placed
on hexagonal sites a little too close (area fraction RANDOM_START_FRACTION, so neighbours
overlap),
and the engine's own contact dynamics push them apart inside the polygon, with damping and
without gravity, until they rest; each disc is then shrunk by what overlap is left (a few
per cent at most), so none overlap and the fill starts free of stress.

Deterministic: the same arguments give bit-identical discs (numpy's seeded generator and the
engine's thread-independent force sums). Lengths in the polygon's unit (SI in the engine).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .geometry import distance_to_segments, orient_ccw, points_in_polygon, polygon_area
from .scene.packing import fill_polygon, random_start_ratio

FloatArray = NDArray[np.float64]

#: Steps of the relaxation, in units of the contact's critical time sqrt(m / k) / 5.
RELAX_STEPS = 7500
#: A disc left overlapping by more than this fraction of its radius is dropped, not shrunk.
MAX_SHRINK = 0.1


def _edge_quads(poly: FloatArray, width: float, inset: float) -> list[list[list[float]]]:
    """Each edge of a CCW polygon, moved ``inset`` inwards, as a quad extruded ``width``
    outwards: the walls of the box (the inset keeps the discs ``inset`` clear of the edges)."""
    quads = []
    for k in range(poly.shape[0]):
        a, b = poly[k], poly[(k + 1) % poly.shape[0]]
        e = b - a
        n = np.array([e[1], -e[0]]) / math.hypot(*e)  # outward for a CCW polygon
        a, b = a - inset * n, b - inset * n
        quads.append([a.tolist(), (a + width * n).tolist(), (b + width * n).tolist(), b.tolist()])
    return [orient_ccw(np.asarray(q)).tolist() for q in quads]


def _relax(
    x: FloatArray,
    y: FloatArray,
    r: FloatArray,
    poly: FloatArray,
    density: float,
    stiffness: float,
    inset: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Damped contact dynamics of the discs inside the polygon's walls (moved ``inset`` in),
    no gravity."""
    from .model import build_model
    from .physics_plan import make_plan
    from .run import _phase
    from .scene.schema import Scene
    from .stepper import Stepper

    # Schema validation only: at a concave corner two edge walls overlap, which check_scene
    # refuses in a user's scene but is harmless for a box.
    scene = Scene.model_validate({
        "materials": {"w": {"density": density, "normal_stiffness": stiffness},
                      "box": {"density": density, "normal_stiffness": 10.0 * stiffness}},
        "bodies": [{"name": "fill", "material": "w", "role": "water",
                    "discs": np.column_stack((x, y, r)).tolist()}],
        "elements": [{"name": f"edge{k}", "material": "box", "corners": q}
                     for k, q in enumerate(_edge_quads(poly, 2.0 * float(r.max()), inset))],
        "damping": {"global": 0.5, "local": {"normal": 0.7}},
        "run": {"gravity": 0.0, "duration": 1.0, "turn_on": {"skip": True}},
    })  # fmt: skip
    model = build_model(scene)
    plan = make_plan(scene)
    m = float(np.median(model.mass))
    dt = 0.2 * math.sqrt(m / (0.5 * stiffness))  # two coatings in series
    s = Stepper(model, plan, dt)
    s.phase = _phase(scene, model, plan, turn_on=False)
    s.advance(RELAX_STEPS)
    return s.by_gid(s.x), s.by_gid(s.y)


def _pairs(xy: FloatArray, cutoff: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Index pairs (i < j in no particular sense, each once) closer than ``cutoff``."""
    n = xy.shape[0]
    c = np.floor((xy - xy.min(axis=0)) / cutoff).astype(np.int64) + 1
    ny = int(c[:, 1].max()) + 2
    key = c[:, 0] * ny + c[:, 1]
    order = np.argsort(key, kind="stable")
    sk = key[order]
    ii, jj = [], []
    for ox, oy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
        lo = np.searchsorted(sk, key + ox * ny + oy, side="left")
        cnt = np.searchsorted(sk, key + ox * ny + oy, side="right") - lo
        i = np.repeat(np.arange(n), cnt)
        first = np.repeat(np.cumsum(cnt) - cnt, cnt)
        j = order[np.repeat(lo, cnt) + np.arange(i.size) - first]
        keep = j > i if (ox, oy) == (0, 0) else np.ones(i.size, dtype=bool)
        ii.append(i[keep])
        jj.append(j[keep])
    i, j = np.concatenate(ii), np.concatenate(jj)
    d = xy[j] - xy[i]
    close = np.einsum("ij,ij->i", d, d) < cutoff * cutoff
    return i[close], j[close]


def random_fill(
    polygon: Any,
    radius: float,
    *,
    polydispersity: float = 0.2,
    seed: int = 0,
    clearance: float = 0.0,
    density: float = 1000.0,
    stiffness: float | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Fill ``polygon`` with a jammed, stress-free disordered packing; return ``(x, y, r)``.

    ``radius`` is the largest disc radius (length); radii are uniform in [radius (1 - p),
    radius] before the final shrink, which takes at most MAX_SHRINK of a radius (discs that
    would lose more are dropped). ``density`` (kg/m^3) and ``stiffness`` (coating, N/m) only
    set the relaxation's time scale: without gravity its outcome does not depend on them, as
    the step count is fixed in units of sqrt(m / k). Every disc ends inside the polygon at
    least r + ``clearance`` from its edges, and no two overlap. Output sorted by (y, x).
    """
    p = float(polydispersity) or 0.2
    poly = orient_ccw(np.asarray(polygon, dtype=float))
    rs = radius / random_start_ratio(p)
    x0, y0, _ = fill_polygon(poly, rs, "hex", clearance=clearance)
    rng = np.random.default_rng(seed)
    r = rng.uniform(radius * (1.0 - p), radius, size=x0.size)
    if stiffness is None:
        stiffness = density * math.pi * radius * radius * 1e4
    x, y = _relax(x0, y0, r, poly, density, stiffness, clearance)
    xy = np.column_stack((x, y))
    inside = points_in_polygon(xy, poly)
    xy, r = xy[inside], r[inside]
    # What overlap is left: each disc shrinks by half its largest pair overlap and by all of
    # its reach past the boundary, which removes every overlap (r_i + r_j - s_i - s_j <= d).
    i, j = _pairs(xy, 2.0 * radius)
    d = xy[j] - xy[i]
    over = np.maximum(r[i] + r[j] - np.hypot(d[:, 0], d[:, 1]), 0.0)
    shrink = np.zeros(r.size)
    np.maximum.at(shrink, i, 0.5 * over)
    np.maximum.at(shrink, j, 0.5 * over)
    shrink = np.maximum(shrink, r + clearance - distance_to_segments(xy, poly))
    keep = shrink < MAX_SHRINK * r
    xy, r = xy[keep], (r - np.maximum(shrink, 0.0) * (1.0 + 1e-9) - 1e-12 * radius)[keep]
    if r.size == 0:
        raise ValueError(f"polygon is smaller than one disc of radius {radius:g}")
    order = np.lexsort((xy[:, 0], xy[:, 1]))
    return (
        np.ascontiguousarray(xy[order, 0]),
        np.ascontiguousarray(xy[order, 1]),
        np.ascontiguousarray(r[order]),
    )


def area_fraction(polygon: Any, r: FloatArray) -> float:
    """Disc area over polygon area."""
    return float(np.sum(math.pi * r * r)) / abs(polygon_area(np.asarray(polygon, dtype=float)))
