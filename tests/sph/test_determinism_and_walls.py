"""Thread determinism and rigid quad kinematics."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from tsunami2d.analysis import validation_sph as cases
from tsunami2d.sph import walls


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_bitwise_identical_on_one_and_two_threads() -> None:
    """Reference: the gather formulation (no atomics, fixed neighbour order, serial sums) must
    give bitwise identical trajectories for any thread count: dam break at H/dp = 10, 400
    steps (several list rebuilds), positions compared with ==."""
    old = numba.get_num_threads()
    out = []
    try:
        for n in (1, 2):
            numba.set_num_threads(n)
            m = cases.dam_break(h_over_dp=10)
            m.step(400)
            out.append(m.positions_in_initial_order() + (m.t,))
    finally:
        numba.set_num_threads(old)
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert out[0][2] == out[1][2]


def test_rigid_quad_motion() -> None:
    """Reference: rigid-body kinematics, v = v_c + omega x r, a = a_c + alpha x r - omega^2 r
    (exact to round-off), and the moved quad's corners contain its moved particles."""
    quad = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 0.5], [0.0, 0.5]]])
    x, y, q, r0x, r0y, n0x, n0y = walls.quad_wall_particles(quad, 0.05, 3)
    kin = np.array([[2.0, 1.0, 0.3, 0.5, -0.2, 1.5, 0.1, 0.2, -0.7]])
    out = [np.empty_like(x) for _ in range(8)]
    walls.rigid_wall_update(q, r0x, r0y, n0x, n0y, kin, *out)
    wx, wy, wvx, wvy, wax, way, _, _ = out
    rx, ry = wx - 2.0, wy - 1.0
    assert np.allclose(wvx, 0.5 - 1.5 * ry, atol=1e-14)
    assert np.allclose(wvy, -0.2 + 1.5 * rx, atol=1e-14)
    assert np.allclose(wax, 0.1 + 0.7 * ry - 2.25 * rx, atol=1e-13)
    assert np.allclose(way, 0.2 - 0.7 * rx - 2.25 * ry, atol=1e-13)
    corners = walls.moved_corners(quad, kin)
    for i in range(x.shape[0]):
        d, _, _ = walls.max_penetration(wx[i : i + 1], wy[i : i + 1], corners)
        assert d > 0.0


def test_watchdog_diagnoses() -> None:
    """Reference: the watchdog contract (docs/sph.md): a density outside [0.8, 1.2] rho0, a
    fluid particle more than 0.5 dp inside a quad, and a non-finite velocity each raise
    SphWatchdogError naming the cause and the particle."""
    from tsunami2d.sph import SphWatchdogError

    m = cases.hydrostatic_tank(h_over_dp=10)
    m.check()
    i = 7
    m.frho[i] = 0.7 * m.params.rho0
    with pytest.raises(SphWatchdogError, match="density outside"):
        m.check()
    m.frho[i] = m.params.rho0
    m.fy[i] = -0.6 * m.params.dp  # into the bed quad
    with pytest.raises(SphWatchdogError, match="inside quad 1"):
        m.check()
    m.fy[i] = 0.2
    m.fvx[i] = np.nan
    with pytest.raises(SphWatchdogError, match="non-finite vx"):
        m.check()


def test_the_fill_keeps_dp_over_2_off_every_wall() -> None:
    """Water filling a polygon whose sloped side is a beach quad's face: no particle starts
    closer than dp/2 to the quad (a lattice particle nearer than the wall particles' spacing
    is thrown off at t = 0); an axis-aligned tank keeps its full lattice (the rows lie dp/2
    from its walls)."""
    from tsunami2d.sph.model import SphModel, SphParams
    from tsunami2d.sph.walls import depth_in_quads

    dp = 0.05
    p = SphParams(dp=dp, c0=20.0)
    beach = [[1.0, -0.3], [3.0, -0.3], [3.0, 1.0], [1.0, 0.0]]  # face from (1, 0) to (3, 1)
    bed = [[-0.3, -0.3], [1.0, -0.3], [1.0, 0.0], [-0.3, 0.0]]
    wall = [[-0.3, 0.0], [0.0, 0.0], [0.0, 1.0], [-0.3, 1.0]]
    water = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.5), (0.0, 0.5)]
    m = SphModel.from_polygons(p, [water], [bed, wall, beach])
    depth = depth_in_quads(m.fx, m.fy, np.array([bed, wall, beach], dtype=float))
    assert depth.max() <= -0.5 * dp * (1 - 1e-6)
    full = 0.75 / dp**2  # the polygon's area over dp^2: 300
    assert 0.9 * full < m.n_fluid < full  # measured 290: ten along the slope left out
    tank = SphModel.from_polygons(p, [[(0, 0), (1, 0), (1, 0.5), (0, 0.5)]], [bed, wall])
    assert tank.n_fluid == 200
