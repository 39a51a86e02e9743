"""Fills made by the engine's own contact dynamics, for water: "fluid" (the default water fill:
settled under gravity to the polygon's top) and "random" (jammed without gravity).

"fluid": a loose polydisperse fill (radii uniform in [0.6 r, r]) collapses under gravity and
settles by about a third of its depth. Settled that way, disc water passes nearly the whole
hydrostatic thrust to a wall (docs/accuracy.md), because the stress it locks in is formed by
flow. So the polygon is filled loose, topped up with more loose discs in a column above its
top edge (the still-water level), and the whole settles under gravity inside walls on the
polygon's edges; the discs above the top are then taken off. The result stands at the
polygon's level, at rest under gravity, before the scene's own turn-on starts.

"random":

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
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tsunami2d.core.geometry import (
    distance_to_segments,
    orient_ccw,
    points_in_polygon,
    polygon_area,
    top_edges,
)
from tsunami2d.scene.packing import fill_polygon, random_start_ratio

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
    from tsunami2d.dem.stepper import Stepper
    from tsunami2d.planning.terms import make_plan
    from tsunami2d.scene.schema import Scene
    from tsunami2d.setup.assemble import assemble
    from tsunami2d.setup.phases import phase_of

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
    model = assemble(scene)
    plan = make_plan(scene)
    m = float(np.median(model.mass))
    dt = 0.2 * math.sqrt(m / (0.5 * stiffness))  # two coatings in series
    s = Stepper(model, plan, dt)
    s.phase = phase_of(scene, model, plan, turn_on=False)
    s.advance(RELAX_STEPS)
    return s.by_gid(s.x), s.by_gid(s.y)


def _union_with_top_columns(poly: FloatArray, height: float) -> FloatArray:
    """The CCW polygon with a column ``height`` high raised on each of its top edges (the
    still-water level): each top edge, which runs right to left, becomes up, across, down."""
    level = float(poly[:, 1].max())
    tops = {k: (x0, x1) for k, x0, x1 in top_edges(poly, level)}
    out: list[list[float]] = []
    for k in range(poly.shape[0]):
        out.append(poly[k].tolist())
        if k in tops:
            x0, x1 = tops[k]
            out += [[x1, level + height], [x0, level + height]]
    return np.asarray(out)


def _settle(
    x: FloatArray,
    y: FloatArray,
    r: FloatArray,
    walls: FloatArray,
    material: dict[str, Any],
    wall_stiffness: float,
    gravity: float,
    thickness: float,
    inset: float,
    progress: Callable[[Any], None] | None = None,
    wall0: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Gravity turn-on (the scene's own, tsunami2d.run.simulate) of the discs inside the polygon
    ``walls`` (edges moved ``inset`` in); returns the settled centres. ``progress`` gets
    the turn-on's reports as phase "fill" (the first 5 % of an analysis)."""
    from tsunami2d.core.threads import ThreadGovernor
    from tsunami2d.dem.settle import turn_on
    from tsunami2d.dem.stepper import Stepper
    from tsunami2d.planning.terms import make_plan
    from tsunami2d.scene.schema import Scene
    from tsunami2d.setup.assemble import assemble
    from tsunami2d.setup.phases import domain_box, phase_of
    from tsunami2d.setup.timestep import time_step

    depth = float(np.ptp(walls[:, 1]))
    scene = Scene.model_validate({
        "thickness": thickness,
        "materials": {"w": material, "box": {"density": 1000.0,
                                            "normal_stiffness": wall_stiffness}},
        "bodies": [{"name": "fill", "material": "w", "role": "water",
                    "discs": np.column_stack((x, y, r)).tolist()}],
        "elements": [{"name": f"edge{k}", "material": "box", "corners": q}
                     for k, q in enumerate(_edge_quads(walls, 2.0 * float(r.max()), inset))],
        "damping": {"local": {"normal": 0.5}},
        # Settling a collapse takes a few tens of free-fall times over the depth. The overlap
        # limit is the scene's own turn-on's business (soft water presses deeper than 5 %).
        "run": {"gravity": gravity, "duration": 1.0, "safety_factor": 0.2,
                "turn_on": {"energy_ratio": 1e-6, "max_overlap": 0.5,
                            "max_time": max(30.0, 100.0 * math.sqrt(depth / gravity))}},
    })  # fmt: skip
    model = assemble(scene)
    plan = make_plan(scene)
    dt, _ = time_step(scene, model)
    governor = ThreadGovernor(model.n_discs)
    s = Stepper(model, plan, dt)
    s.governor = governor
    s.phase = phase_of(scene, model, plan, turn_on=True)
    t0 = time.perf_counter() if wall0 is None else wall0
    # The fill starts at rest, so KE/PE is tiny until it has fallen: not settled before two
    # free-fall times over its height.
    fall = 2.0 * math.sqrt(2.0 * float(np.ptp(y) + 2.0 * r.max()) / gravity)
    try:
        turn_on(scene, s, domain_box(scene, model), progress, None, t0, [], phase="fill",
                 share=0.05, min_steps=int(math.ceil(fall / dt)))  # fmt: skip
    finally:
        governor.close()
    return s.by_gid(s.x), s.by_gid(s.y)


#: Area fraction the fluid fill's loose discs are topped up to before settling: a little above
#: what a settled polydisperse (p = 0.4) fill reaches (0.81-0.83 measured), so the settled
#: fill overtops the polygon and the surplus is taken off.
FLUID_TOP_UP_FRACTION = 0.87
FLUID_POLYDISPERSITY = 0.4


def fluid_fill(
    polygon: Any,
    radius: float,
    *,
    material: dict[str, Any],
    gravity: float,
    thickness: float = 1.0,
    polydispersity: float = FLUID_POLYDISPERSITY,
    seed: int = 0,
    clearance: float = 0.0,
    settle: bool = True,
    progress: Callable[[Any], None] | None = None,
    wall0: float | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Fill ``polygon`` with water discs settled under gravity to its top; return (x, y, r).

    ``radius`` (m) is the largest radius; radii are uniform in [radius (1 - p), radius].
    ``material`` is the body's material (SI schema fields), ``gravity`` in m/s^2 and
    ``thickness`` in m: the settling uses the scene's contact law, so the fill comes out at
    rest under the scene's own gravity. The polygon needs a horizontal top edge (the
    still-water level; several at the same height are fine, e.g. around a caisson). The
    discs are inside the polygon, their centres at or below its top, at most touching its
    edges by the overlap their weight presses into them. Output sorted by (y, x).
    ``settle=False`` returns the loose, topped-up discs before settling (for a cost estimate:
    about 6 % more discs than the settled fill keeps). ``progress`` receives the settling's
    :class:`tsunami2d.core.progress.Progress` (phase "fill"), with wall times from ``wall0``.
    """
    from tsunami2d.scene.schema import Material
    from tsunami2d.setup.materials import stiffness

    p = float(polydispersity) or FLUID_POLYDISPERSITY
    poly = orient_ccw(np.asarray(polygon, dtype=float))
    x, y, r = fill_polygon(poly, radius, "polydisperse", polydispersity=p, seed=seed,
                           clearance=clearance)  # fmt: skip
    area = abs(polygon_area(poly))
    loose = float(np.sum(math.pi * r * r))
    deficit = FLUID_TOP_UP_FRACTION * area - loose
    level = float(poly[:, 1].max())
    # Columns only on top edges wide enough for a disc (a sliver beside a caisson is not).
    tops = [(x0, x1) for _, x0, x1 in top_edges(poly, level) if x1 - x0 > 2.2 * radius]
    width = sum(x1 - x0 for x0, x1 in tops)
    if not tops:
        raise ValueError(
            "packing 'fluid' needs a polygon with a horizontal top edge (the still-water "
            "level) at least a disc wide to top the fill up from; use packing 'random' or "
            "'hex' for this shape"
        )
    if deficit > 0.0:
        # Columns on the top edges, filled with the same lattice and taken from the bottom up
        # until they hold the deficit (1.5x and two rows of margin for the lattice's gaps).
        # Their discs are a radius above the level and the polygon's a radius below it, so
        # none overlap.
        height = 1.5 * deficit / (loose / area * width) + 4.0 * radius
        cols = [fill_polygon([[x0, level], [x1, level], [x1, level + height],
                              [x0, level + height]], radius, "polydisperse",
                             polydispersity=p, seed=seed + 1 + k,
                             origin=poly.min(axis=0) + radius)
                for k, (x0, x1) in enumerate(tops)]  # fmt: skip
        ux, uy, ur = (np.concatenate([c[i] for c in cols]) for i in range(3))
        order = np.argsort(uy, kind="stable")
        keep = order[: int(np.searchsorted(np.cumsum(math.pi * ur[order] ** 2), deficit)) + 1]
        x, y, r = (
            np.concatenate((x, ux[keep])),
            np.concatenate((y, uy[keep])),
            np.concatenate((r, ur[keep])),
        )
        walls = _union_with_top_columns(poly, float((y + r).max()) - level + 2.0 * radius)
    else:
        walls = poly
    if not settle:
        return x, y, r
    mat = Material.model_validate(material)
    kn, _ = stiffness(mat, thickness)
    x, y = _settle(
        x, y, r, walls, material, 10.0 * kn, gravity, thickness, clearance, progress, wall0
    )
    settled = (y <= level) & points_in_polygon(np.column_stack((x, y)), poly)
    x, y, r = x[settled], y[settled], r[settled]
    if r.size == 0:
        raise ValueError(f"polygon is smaller than one disc of radius {radius:g}")
    order = np.lexsort((x, y))
    return (
        np.ascontiguousarray(x[order]),
        np.ascontiguousarray(y[order]),
        np.ascontiguousarray(r[order]),
    )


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
