"""Water at rest: density diffusion, wall thrust, settling."""

from __future__ import annotations

import numpy as np

from tsunami2d.analysis import validation_sph as cases
from tsunami2d.sph.forces import PRM_DELTA, PRM_GX, PRM_GY


def _drho(model, delta: float, gravity: tuple[float, float]) -> np.ndarray:  # type: ignore[no-untyped-def]
    model.prm[PRM_DELTA] = delta
    model.prm[PRM_GX], model.prm[PRM_GY] = gravity
    return model.rates()[0]


def test_density_diffusion_vanishes_at_hydrostatic_rest() -> None:
    """Reference: Fourtakas et al. 2019 (Comput. Fluids 190:346): the hydrostatic-corrected
    diffusion is zero for rho = rho0 + rho0 g (y_s - y)/c0^2. Tolerance: |D| h/(rho0 c0) < 1e-10
    for every particle (D = drho/dt with delta = 0.1 minus drho/dt with delta = 0). The plain
    Molteni & Colagrossi 2009 term (no correction, obtained by zeroing g in the diffusion) is
    checked to be > 1e-5 on the same state, so the test can fail. Sign: a particle made denser
    than its neighbours must lose density (D < 0)."""
    m = cases.hydrostatic_tank(h_over_dp=20)
    p = m.params
    scale = p.rho0 * p.c0 / p.h
    base = _drho(m, 0.0, p.gravity)
    d_fourtakas = _drho(m, 0.1, p.gravity) - base
    d_molteni = _drho(m, 0.1, (0.0, 0.0)) - base
    assert np.max(np.abs(d_fourtakas)) / scale < 1e-10
    assert np.max(np.abs(d_molteni)) / scale > 1e-5
    i = int(np.argmin(np.hypot(m.fx - 0.5, m.fy - 0.25)))
    m.frho[i] *= 1.001
    d = _drho(m, 0.1, p.gravity) - _drho(m, 0.0, p.gravity)
    assert d[i] < 0.0


def test_hydrostatic_tank_wall_thrust_and_rest() -> None:
    """Reference: hydrostatics, thrust on a vertical wall rho g H^2/2 per unit width
    (1 m wide, H = 0.5 m, H/dp = 20, c0 = 20 sqrt(gH), alpha = 0.02). After 1.5 s of settling
    the horizontal force of the water on the left wall quad is within 2 % of rho g H^2/2
    (measured: see docs/sph.md), the bed carries the weight within 2 %, and KE/PE < 1e-4.
    Diagnostics on the same state: the surface elevation at x = 0.5 m is H within 1 %, and the
    pressure probe on the left wall face at y = H/2 reads rho g H/2 within 2 %."""
    m = cases.hydrostatic_tank(h_over_dp=20)
    p = m.params
    g = -p.gravity[1]
    H = 0.5
    m.advance_to(1.5)
    loads = m.quad_loads()
    thrust = -loads[0, 0]
    ref = p.rho0 * g * H * H / 2.0
    assert abs(thrust / ref - 1.0) < 0.02, thrust / ref
    weight = float(np.sum(m.fm)) * g
    assert abs(-loads[1, 1] / weight - 1.0) < 0.02
    e = m.energies()
    assert e.kinetic / e.potential < 1e-4
    assert abs(m.surface_elevation(0.5) / H - 1.0) < 0.01
    assert abs(m.probe_pressure(0.0, 0.25) / (p.rho0 * g * 0.25) - 1.0) < 0.02
