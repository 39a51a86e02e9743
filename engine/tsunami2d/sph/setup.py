"""Initial fluid particles: a polygon filled on a square lattice, hydrostatic density."""

from __future__ import annotations

import math

import numpy as np


def sound_speed(g: float, h_max: float, v_max_expected: float = 0.0) -> float:
    """Artificial sound speed c0 = max(20 sqrt(g H_max), 10 v_max) [m/s].

    g [m/s^2], h_max the largest water depth or column height [m], v_max_expected the largest
    flow speed expected [m/s] (e.g. 2 sqrt(g H) for a dam break, the impact speed of a slide).
    20 sqrt(gH) keeps the density fluctuations of gravity waves and dam breaks under ~1 %
    (Marrone et al. 2011; DualSPHysics coefsound = 20); 10 v_max keeps the Mach number <= 0.1,
    i.e. |rho - rho0|/rho0 <~ Ma^2 = 1 % for dynamic pressures.
    """
    return max(20.0 * math.sqrt(g * h_max), 10.0 * v_max_expected)


def _inside(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test (any simple polygon)."""
    inside = np.zeros(px.shape, dtype=bool)
    n = poly.shape[0]
    for k in range(n):
        x1, y1 = poly[k]
        x2, y2 = poly[(k + 1) % n]
        if y1 == y2:
            continue
        cond = (y1 > py) != (y2 > py)
        xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cond & (px < xc)
    return inside


def surface_height(px: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Highest point of the polygon boundary above each abscissa px [m] (the free surface)."""
    top = np.full(px.shape, -np.inf)
    n = poly.shape[0]
    for k in range(n):
        x1, y1 = poly[k]
        x2, y2 = poly[(k + 1) % n]
        lo, hi = min(x1, x2), max(x1, x2)
        on = (px >= lo) & (px <= hi)
        if x1 == x2:
            yk = np.full(px.shape, max(y1, y2))
        else:
            yk = y1 + (px - x1) * (y2 - y1) / (x2 - x1)
        top = np.where(on, np.maximum(top, yk), top)
    return top


def fill_polygon(
    polygon: np.ndarray | list[tuple[float, float]],
    dp: float,
    rho0: float,
    c0: float,
    g: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fluid particles filling a simple polygon (vertices in order) [m]: (x, y, rho, m).

    Square lattice of spacing dp [m] starting dp/2 from the polygon's bounding box (so the
    first row/column of an axis-aligned rectangle is dp/2 from its edges), masses rho0 dp^2
    [kg/m], hydrostatic density rho = rho0 + rho0 g (y_s(x) - y) / c0^2 [kg/m^3] with y_s(x)
    the top of the polygon above x (a sloped top gives a sloped free surface), gravity g
    [m/s^2] along -y, linear EOS p = c0^2 (rho - rho0). Velocities are zero.
    """
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    x0, y0 = poly.min(axis=0)
    x1, y1 = poly.max(axis=0)
    nx = int(math.floor((x1 - x0) / dp + 1e-9))
    ny = int(math.floor((y1 - y0) / dp + 1e-9))
    xs = x0 + (np.arange(nx) + 0.5) * dp
    ys = y0 + (np.arange(ny) + 0.5) * dp
    gx, gy = np.meshgrid(xs, ys)
    px = gx.ravel()
    py = gy.ravel()
    keep = _inside(px, py, poly)
    px = px[keep]
    py = py[keep]
    ysurf = surface_height(px, poly)
    rho = rho0 + rho0 * g * (ysurf - py) / (c0 * c0)
    m = np.full(px.shape, rho0 * dp * dp)
    return px, py, rho, m
