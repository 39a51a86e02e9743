"""A dense basin of 1e5 discs shaken by a base acceleration history for 10 s stays stable.

Lean by design (~20-25 s wall on one thread of the 2-core CI machine, measured in
docs/stability.md): the water springs are chosen soft, so that the automatic step is ~4.3 ms
and 10 s take ~2300 steps. What keeps soft springs honest is the static overlap under the
water's own weight, which does not depend on the radius at a fixed critical step dt_c =
sqrt(m/k): a column of N discs squeezes its bottom contact by about N g dt_c^2 / sqrt(3) (two
contacts at 30 deg carry each disc in a hexagonal lattice). With N = 100 rows and dt_c = 23 ms
that is ~0.3 m; discs of 10 m radius keep it at ~3 % of the radius.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import tsunami2d
from tsunami2d.core.geometry import points_in_polygon

R = 10.0  # m, disc radius
COLS, ROWS = 1000, 100  # hexagonal lattice: ~1e5 discs
DT_C = 0.025  # s, the critical step the springs are chosen for (before the fill's own radii)
DURATION = 10.0  # s


def dense_basin() -> dict[str, Any]:
    """A 20 km x 1.7 km basin of water discs (hexagonal fill) on a bed between two walls,
    shaken horizontally (0.3 g at 1 Hz) and vertically (0.1 g at 1.7 Hz), ramped in over 2 s,
    with light contact damping (zeta = 0.1). No turn-on: the packing settles under gravity
    while it is shaken, the harder start."""
    length = 2 * R * COLS
    depth = math.sqrt(3) * R * ROWS
    m = 1000.0 * math.pi * R * R  # kg, a disc of unit thickness
    k = 2.0 * m / DT_C**2  # N/m per coating; a contact is two coatings in series (k / 2)
    t = np.linspace(0.0, DURATION, 501)
    ramp = np.minimum(1.0, t / 2.0)
    ax = 0.3 * 9.81 * np.sin(2 * math.pi * t) * ramp
    ay = 0.1 * 9.81 * np.sin(2 * math.pi * 1.7 * t) * ramp
    wall = 3.0 * depth
    return {
        "materials": {"water": {"density": 1000.0, "normal_stiffness": k},
                      "rock": {"density": 2600.0, "normal_stiffness": k}},
        "bodies": [{"name": "water", "material": "water", "role": "water",
                    "fill": {"polygon": [[0, 0], [length, 0], [length, depth], [0, depth]],
                             "radius": R, "packing": "hex"}}],
        "elements": [
            {"name": "bed", "material": "rock",
             "corners": [[-10 * R, -4 * R], [length + 10 * R, -4 * R], [length + 10 * R, 0],
                         [-10 * R, 0]]},
            {"name": "left", "material": "rock",
             "corners": [[-10 * R, 0], [0, 0], [0, wall], [-10 * R, wall]]},
            {"name": "right", "material": "rock",
             "corners": [[length, 0], [length + 10 * R, 0], [length + 10 * R, wall],
                         [length, wall]]},
        ],
        "damping": {"local": {"normal": 0.1}},
        "domain": {"xmin": -20 * R, "xmax": length + 20 * R, "ymin": -10 * R, "ymax": 2 * wall},
        "run": {"duration": DURATION, "turn_on": {"skip": True}},
        "disturbances": [{"kind": "base_acceleration",
                          "table": [[float(a), float(b), float(c)]
                                    for a, b, c in zip(t, ax, ay, strict=True)]}],
        "outputs": {"sample_interval": 0.1, "energy": True, "frames": {"interval": 2.5}},
    }  # fmt: skip


@pytest.mark.slow
def test_dense_basin_shaken_for_10_s(tmp_path: Any) -> None:
    """Completes, stays finite, conserves its discs (none removed, none beyond the domain),
    none inside an element at any frame, and the mechanical energy never gains more than the
    work the shaking put in (damped: the difference is what the dashpots took). The books
    close within 1e-4 of the initial potential energy (measured 1e-5, docs/stability.md)."""
    sc = dense_basin()
    out = tmp_path / "dense.h5"
    summary = tsunami2d.simulate(sc, out=out)
    assert summary.status == "complete"
    assert summary.n_discs > 95_000
    assert summary.removed_discs == 0
    assert summary.dt * summary.steps == pytest.approx(DURATION, abs=summary.dt)
    r = tsunami2d.open_result(out)
    assert r.frames is not None and r.energy is not None  # both were requested
    pos = r.frames.position[:]
    assert pos.shape[1] == summary.n_discs and np.all(np.isfinite(pos))
    d = sc["domain"]
    assert np.all((pos[..., 0] > d["xmin"]) & (pos[..., 0] < d["xmax"]))
    assert np.all((pos[..., 1] > d["ymin"]) & (pos[..., 1] < d["ymax"]))
    for f in range(len(r.frames)):
        for corners in r.frames.element_corners[f]:
            assert not points_in_polygon(pos[f], corners).any()
    e = r.energy
    scale = abs(float(e.potential[0]))
    mech = e.kinetic + e.potential + e.elastic
    assert e.input.max() > 0 and e.dissipated[-1] > 0  # the shaking did work, dashpots took some
    # Energy never exceeds what was put in, up to the books' own closure error (same bound).
    assert np.max(mech - mech[0] - e.input) < 1e-4 * scale
    assert summary.recorders["energy"]["max_balance_error_fraction"] < 1e-4
