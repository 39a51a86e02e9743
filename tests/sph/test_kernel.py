"""Wendland C2 kernel: normalisation and gradient."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad

from tsunami2d.sph.kernel import wendland_f, wendland_w


def test_kernel_integrates_to_one_and_gradient_matches_finite_differences() -> None:
    """Reference: the definition of a normalised kernel, int W dA = 1 (Wendland 1995;
    alpha_D = 7/(4 pi h^2) in 2D). Radial quadrature (scipy quad, tolerance 1e-10) and a
    2D lattice sum at spacing h/20 (tolerance 1e-4). Gradient: F(r) r = dW/dr against a central
    finite difference of W (step 1e-6 h, relative tolerance 1e-6); W and F vanish at r >= 2h."""
    h = 0.037
    total, _ = quad(lambda r: 2.0 * math.pi * r * wendland_w(r, h), 0.0, 2.0 * h, epsabs=1e-13)
    assert abs(total - 1.0) < 1e-10
    d = h / 20.0
    g = (np.arange(-60, 61)) * d
    xx, yy = np.meshgrid(g, g)
    s = sum(wendland_w(float(r), h) for r in np.hypot(xx, yy).ravel()) * d * d
    assert abs(s - 1.0) < 1e-4
    eps = 1e-6 * h
    for q in (0.05, 0.3, 0.7, 1.0, 1.5, 1.9):
        r = q * h
        fd = (wendland_w(r + eps, h) - wendland_w(r - eps, h)) / (2.0 * eps)
        assert abs(wendland_f(r, h) * r - fd) <= 1e-6 * abs(fd)
    assert wendland_w(2.0 * h, h) == 0.0 and wendland_f(2.0 * h, h) == 0.0
