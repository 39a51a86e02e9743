"""A moving quad (piston) pushing water: rigid motion, work books, loads."""

from __future__ import annotations

import numpy as np

from tsunami2d.sph import SphModel, SphParams, sound_speed
from tsunami2d.sph.walls import KIN_SIZE, quad_centres


def test_piston_work_and_energy_balance() -> None:
    """Reference: the work-energy theorem. A piston (the left quad) accelerates at 2 m/s^2 into
    a 0.2 m deep pool (H/dp = 10) for 0.25 s. (1) The mechanical work of the moving wall booked
    by the fluid pass equals the time integral of -F_quad . v_piston from quad_loads sampled
    every step (trapezoid rule, within 3 %); (2) kinetic + potential + compression energy +
    losses - energy from walls stays within 1 % of the initial total; (3) no fluid particle
    gets more than 0.25 dp inside a quad."""
    H, W, dp, acc = 0.2, 0.6, 0.02, 2.0
    p = SphParams(dp=dp, c0=sound_speed(9.81, H, 10 * 0.5))
    L = p.n_layers * dp
    # piston (0) standing on the bed (1), which extends behind it; right wall (2)
    quads = np.array(
        [
            [(-L, 0.0), (0.0, 0.0), (0.0, 2 * H), (-L, 2 * H)],
            [(-L - 0.3, -L), (W, -L), (W, 0.0), (-L - 0.3, 0.0)],
            [(W, -L), (W + L, -L), (W + L, 2 * H), (W, 2 * H)],
        ]
    )
    c = quad_centres(quads)

    def motion(t: float) -> np.ndarray:
        kin = np.zeros((quads.shape[0], KIN_SIZE))
        kin[:, 0:2] = c
        kin[0, 0] = c[0, 0] + 0.5 * acc * t * t
        kin[0, 3] = acc * t
        kin[0, 6] = acc
        return kin

    m = SphModel.from_polygons(p, [[(0.0, 0.0), (W, 0.0), (W, H), (0.0, H)]], quads, motion)
    e0 = m.energies().balance
    work = 0.0
    t_prev = 0.0
    pw_prev = 0.0
    pen = -1.0
    while m.t < 0.25:
        m.step(1)
        f = m.quad_loads()[0]
        pw = -(f[0] * acc * m.t)
        work += 0.5 * (pw + pw_prev) * (m.t - t_prev)
        t_prev, pw_prev = m.t, pw
        pen = max(pen, m.max_penetration()[0])
    e = m.energies()
    assert e.moving_walls > 0.0
    assert abs(e.moving_walls / work - 1.0) < 0.03, (e.moving_walls, work)
    assert abs(e.balance / e0 - 1.0) < 0.01
    assert pen < 0.25 * dp
