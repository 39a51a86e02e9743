"""Hard cases for SPH water stay numerically stable (issue 22, "Stability and the plan").

Each runs a scene through ``tsunami2d.simulate`` and checks: the run completes (the SPH
watchdog stops a run with non-finite values, a density outside 0.8-1.2 rho0, a particle more
than dp/2 inside an element or a collapsed time step), the energy books close, every particle
stays in the tank, and no particle is more than 0.1 dp inside a fixed element in any
recorded frame (five times stricter than the watchdog: a particle under a violent bore may
touch a wall's face, none may enter it). The bounds are stated per case with their reason.
Small versions (a few thousand particles, under a second of simulated time) so that the
suite stays lean. Measured (this session): deepest 0.012 dp (slope, piston), books within
0.07 % (column), 0.17 % (piston), 0.07 % (slope).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import tsunami2d
from tsunami2d.sph.walls import max_penetration

G = 9.80665  # the scenes name no gravity: standard gravity


def wall(name: str, corners: list[list[float]]) -> dict[str, Any]:
    return {"name": name, "material": "wall", "corners": corners}


def scene(
    water: list[list[float]], elements: list[dict[str, Any]], spacing: float, duration: float
) -> dict[str, Any]:
    return {
        "name": "sph_hard_case",
        "materials": {"water": {"density": 1000.0},
                      "wall": {"density": 2600.0, "normal_stiffness": 1e9}},
        "bodies": [{"name": "water", "material": "water", "role": "water", "model": "sph",
                    "sph": {"spacing": spacing}, "fill": {"polygon": water}}],
        "elements": elements,
        "run": {"duration": duration},
        "outputs": {"sample_interval": 0.01, "energy": True,
                    "frames": {"interval": duration / 8}},
    }  # fmt: skip


def run_and_check(sc: dict[str, Any], tmp_path: Any, box: tuple[float, float, float, float],
                  fixed: list[str], balance_bound: float) -> Any:  # fmt: skip
    """Simulate; check completion, the books, the box and no particle in a fixed element."""
    dp = sc["bodies"][0]["sph"]["spacing"]
    out = tmp_path / "sph_hard.h5"
    s = tsunami2d.simulate(sc, out=out)
    assert s.status == "complete", s
    assert s.recorders["energy"]["max_balance_error_fraction"] < balance_bound
    r = tsunami2d.open_result(out)
    pos = np.asarray(r.frames.sph_position)
    assert np.all(np.isfinite(pos))
    xmin, xmax, ymin, ymax = box
    tol = 0.1 * dp
    assert pos[..., 0].min() > xmin - tol and pos[..., 0].max() < xmax + tol
    assert pos[..., 1].min() > ymin - tol and pos[..., 1].max() < ymax + tol
    corners = np.array([e["corners"] for e in sc["elements"] if e["name"] in fixed], dtype=float)
    for k in range(pos.shape[0]):
        depth, i, q = max_penetration(pos[k, :, 0].copy(), pos[k, :, 1].copy(), corners)
        assert depth < 0.1 * dp, (k, fixed[q], depth / dp)
    return s, r


@pytest.mark.slow
def test_a_fine_column_released_from_rest(tmp_path: Any) -> None:
    """A water column 0.3 m high and 0.099 m wide at H/dp = 100 (3 300 particles) collapses
    and strikes the far wall 0.5 m away (t sqrt(g/H) = 2.4; the jet up the wall stays below
    its top). Fine resolution is hard for
    weakly compressible SPH: the time step is small (1.2e-5 s), so pressure noise has many
    steps to grow. Books within 1 % of the initial potential energy (the books are
    second-order in time: measured far below this, see the summary)."""
    H, W, X = 0.3, 0.099, 0.6
    dp = H / 100
    els = [wall("left", [[-0.05, -0.05], [0.0, -0.05], [0.0, 1.2], [-0.05, 1.2]]),
           wall("bed", [[0.0, -0.05], [X, -0.05], [X, 0.0], [0.0, 0.0]]),
           wall("right", [[X, -0.05], [X + 0.05, -0.05], [X + 0.05, 1.2], [X, 1.2]])]  # fmt: skip
    sc = scene([[0, 0], [W, 0], [W, H], [0, H]], els, dp, 2.4 * math.sqrt(H / G))
    s, r = run_and_check(sc, tmp_path, (0.0, X, 0.0, 1.2), ["left", "bed", "right"], 0.01)
    assert s.n_sph_particles == 3300
    # The surge reached the far wall: some water within 2 dp of it in the last frame.
    assert np.asarray(r.frames.sph_position)[-1, :, 0].max() > X - 2 * dp


@pytest.mark.slow
def test_a_piston_pushed_at_twice_the_long_wave_speed(tmp_path: Any) -> None:
    """A piston drives into water 0.2 m deep at 2 sqrt(g h) = 2.8 m/s (smooth start and stop,
    0.25 m stroke) and makes a bore. The sound speed follows the prescribed speed (c0 = 10 x
    2.8 m/s, the engine's rule). No particle crosses the piston (the watchdog allows dp/2; the
    frames are checked against the fixed walls), the books close within 1 % (the piston's
    work is counted), and the water gains the piston's work."""
    h, X = 0.2, 2.0
    dp = h / 20
    v = 2.0 * math.sqrt(G * h)
    stroke = 0.25
    # Displacement of a smooth velocity profile: up over t_r, steady, down over t_r.
    t_r = 0.04
    t_c = (stroke - v * t_r) / v  # steady part
    table = []
    for i in range(41):
        t = (2 * t_r + t_c) * i / 40
        if t < t_r:
            d = v * (t**2 / (2 * t_r))
        elif t < t_r + t_c:
            d = v * (t_r / 2 + (t - t_r))
        else:
            u = t - t_r - t_c
            d = v * (t_r / 2 + t_c + u - u**2 / (2 * t_r))
        table.append([t, d, 0.0])
    # Walls 2 m high: the impulsive start throws a thin jet up the piston's face (measured
    # 1.16 m high at 0.4 s), which must not spill behind it.
    els = [wall("piston", [[-0.05, 0.0], [0.0, 0.0], [0.0, 2.0], [-0.05, 2.0]]),
           wall("bed", [[-0.1, -0.05], [X, -0.05], [X, 0.0], [-0.1, 0.0]]),
           wall("right", [[X, -0.05], [X + 0.05, -0.05], [X + 0.05, 2.0], [X, 2.0]])]  # fmt: skip
    sc = scene([[0, 0], [X, 0], [X, h], [0, h]], els, dp, 0.4)
    sc["disturbances"] = [{"kind": "motion", "elements": ["piston"],
                           "quantity": "displacement", "table": table}]  # fmt: skip
    s, r = run_and_check(sc, tmp_path, (0.0, X, 0.0, 2.0), ["bed", "right"], 0.01)
    assert abs(table[-1][1] - stroke) < 1e-9
    energy = s.recorders["energy"]
    assert energy["final_total"] > energy["initial_total"]
    # Behind the piston's final face (x = stroke) there is no water.
    assert np.asarray(r.frames.sph_position)[-1, :, 0].min() > stroke - 0.5 * dp


@pytest.mark.slow
def test_a_thin_layer_runs_up_a_dry_slope(tmp_path: Any) -> None:
    """A column 0.2 m high collapses onto a dry 1:2 slope (26.6 deg) 0.3 m downstream; a film
    a few particles thick runs up it and falls back. Thin free-surface layers on an inclined
    wall are where particles leak through dummy-particle walls. Books within 1 %; no particle
    inside the slope or the walls in any frame; the water climbed the slope (run-up above
    the column's height / 2, the order of Ritter's front speed 2 sqrt(g H) turned to height,
    reduced by the collapse and the slope)."""
    H = 0.2
    dp = H / 20
    x0, top = 0.3, 0.5
    els = [wall("left", [[-0.05, -0.05], [0.0, -0.05], [0.0, 0.8], [-0.05, 0.8]]),
           wall("bed", [[0.0, -0.05], [x0, -0.05], [x0, 0.0], [0.0, 0.0]]),
           wall("slope", [[x0, -0.05], [x0 + 2 * top, -0.05], [x0 + 2 * top, top],
                          [x0, 0.0]])]  # fmt: skip
    sc = scene([[0, 0], [0.2, 0], [0.2, H], [0, H]], els, dp, 1.0)
    sc["outputs"]["runup"] = [{"name": "slope", "elements": ["slope"], "still_water_level": 0.0}]
    s, r = run_and_check(sc, tmp_path, (0.0, x0 + 2 * top, 0.0, 0.8), ["left", "bed", "slope"],
                         0.01)  # fmt: skip
    assert s.recorders["runup/slope"]["max_elevation"] > 0.5 * H
