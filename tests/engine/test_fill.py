"""Fills made by the engine's dynamics (tsunami2d.setup.fill): "fluid" (settled under gravity to the
polygon's top edge, the default water fill) and "random" (jammed without gravity)."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from tsunami2d import parse_scene
from tsunami2d.core.geometry import distance_to_segments, points_in_polygon
from tsunami2d.scene.packing import count_estimate
from tsunami2d.scene.presets import coating_stiffness
from tsunami2d.setup.fill import MAX_SHRINK, area_fraction, fluid_fill, random_fill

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


# A reservoir with a 1:1.33 shore on the right, still water 1.5 m deep.
RESERVOIR = [[0.0, 0.0], [3.0, 0.0], [5.0, 1.5], [0.0, 1.5]]
WATER = {"density": 1000.0, "normal_stiffness": coating_stiffness(1000.0, 0.1, 1.5, 30.0, 9.80665)}


def fluid(seed: int = 0, stiffer: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    water = dict(WATER, normal_stiffness=stiffer * WATER["normal_stiffness"])
    return fluid_fill(RESERVOIR, 0.1, material=water, gravity=9.80665, seed=seed)


# 16x stiffer: a step 4x shorter, so a fill at rest that is judged settled by its KE/PE
# before it has fallen (as a 1e-5 criterion did without the free-fall minimum) fails here.
@pytest.mark.parametrize("stiffer", [1.0, 16.0])
def test_fluid_fill_settles_to_the_polygons_top_and_stays_inside(stiffer: float) -> None:
    """The settled fill stands at the still-water level everywhere, the shallow shore
    included: in each 0.5 m slab across the top the highest centre is within 2 r_max below
    the level (and none above it). It is inside the polygon, pressed into the edges and into
    each other by its weight only (overlaps < 2 % of r: a 15-disc column under sound ratio 30
    presses ~0.3 %), at the settled area fraction of polydisperse discs (0.78-0.86), radii in
    [0.6 r, r]."""
    x, y, r = fluid(stiffer=stiffer)
    pts = np.column_stack((x, y))
    assert points_in_polygon(pts, RESERVOIR).all()
    assert y.max() <= 1.5
    for x0 in np.arange(0.0, 4.5, 0.5):
        slab = (x >= x0) & (x < x0 + 0.5)
        assert slab.any() and y[slab].max() > 1.5 - 0.2
    below = y < 1.5 - 0.2  # the top edge is the free surface, no wall
    assert np.all(distance_to_segments(pts[below], RESERVOIR) >= 0.98 * r[below])
    assert pairs_min_gap(x, y, r) >= -0.02 * 0.1
    assert 0.78 < area_fraction(RESERVOIR, r) < 0.86
    assert r.max() <= 0.1 and r.min() >= 0.06


def test_fluid_fill_is_deterministic_and_seeded() -> None:
    a, b, c = fluid(1), fluid(1), fluid(2)
    for u, v in zip(a, b, strict=True):
        assert np.array_equal(u, v)
    assert a[0].size != c[0].size or not np.array_equal(a[0], c[0])


def test_fluid_is_the_default_water_fill_and_needs_a_top_edge() -> None:
    """Water fills default to 'fluid', other bodies to 'hex'; a fluid polygon without a
    horizontal top edge at least a disc wide is refused at its packing."""
    body = {"name": "w", "material": "m", "role": "water",
            "fill": {"polygon": RESERVOIR, "radius": 0.1}}  # fmt: skip
    rock = {"name": "r", "material": "m", "role": "rock",
            "fill": {"polygon": [[6, 0], [7, 0], [7, 1], [6, 1]], "radius": 0.1}}  # fmt: skip
    scene = {"materials": {"m": WATER}, "bodies": [body, rock], "run": {"duration": 1.0}}
    s = parse_scene(scene)
    assert [b.fill.packing for b in s.bodies if b.fill] == ["fluid", "hex"]
    # A triangle, apex up; a notch whose top edges are both narrower than a disc.
    for poly in (
        [[0, 0], [2, 0], [1, 1.5]],
        [[0, 0], [2, 0], [2, 1], [1.9, 1], [1.9, 0.5], [0.1, 0.5], [0.1, 1], [0, 1]],
    ):
        body["fill"]["polygon"] = poly
        with pytest.raises(ValidationError) as info:
            parse_scene(scene)
        errs = info.value.errors()
        assert [e["loc"] for e in errs] == [("bodies", 0, "fill", "packing")]
        assert "horizontal top edge" in errs[0]["msg"]


def test_fluid_fill_beside_a_caisson_tops_up_only_where_a_disc_fits() -> None:
    """Water around a caisson standing in it (the polygon wraps the caisson): the top edge is
    cut in two, one part too narrow for a disc. The fill still stands at the level on the
    wide side, and nothing is put in the sliver."""
    pool = [[0, 0], [4, 0], [4, 1.5], [3.9, 1.5], [3.9, 0.5], [3.0, 0.5], [3.0, 1.5], [0, 1.5]]
    x, y, r = fluid_fill(pool, 0.1, material=WATER, gravity=9.80665)
    assert points_in_polygon(np.column_stack((x, y)), pool).all()
    assert not np.any(x > 3.0 + 0.05) or np.all(y[x > 3.0] < 0.5 + 0.1)
    for x0 in np.arange(0.0, 3.0, 0.5):
        slab = (x >= x0) & (x < x0 + 0.5)
        assert y[slab].max() > 1.5 - 0.2
