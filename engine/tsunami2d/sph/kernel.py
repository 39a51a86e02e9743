"""Wendland C2 kernel in 2D (Wendland 1995), support radius 2h.

W(r, h) = alpha_D (1 - q/2)^4 (2q + 1),   q = r/h in [0, 2],   alpha_D = 7 / (4 pi h^2),
grad_a W_ab = F(r, h) (x_a - x_b)   with   F = (dW/dr)/r = -5 alpha_D (1 - q/2)^3 / h^2.
"""

from __future__ import annotations

import math

from tsunami2d.core.jit import jit


@jit(inline="always")
def alpha_d(h: float) -> float:
    """Normalisation alpha_D = 7/(4 pi h^2) of the 2D Wendland C2 kernel [1/m^2]."""
    return 7.0 / (4.0 * math.pi * h * h)


@jit(inline="always")
def wendland_w(r: float, h: float) -> float:
    """Kernel value W(r, h) [1/m^2]; zero for r >= 2h."""
    q = r / h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    t2 = t * t
    return alpha_d(h) * t2 * t2 * (2.0 * q + 1.0)


@jit(inline="always")
def wendland_f(r: float, h: float) -> float:
    """Gradient factor F(r, h) = W'(r)/r [1/m^4]: grad_a W_ab = F (x_a - x_b); zero for r >= 2h."""
    q = r / h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return -5.0 * alpha_d(h) * t * t * t / (h * h)
