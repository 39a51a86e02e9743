"""Regression of the LAMMPS-comparison bed (benchmarks/vs_lammps.py) and of the engine's
mass-proportional dashpot option it uses.

The bed: a 40 x 10 hexagonal tile of polydisperse discs settled by the engine (16000 steps),
then 1000 steps
of the LAMMPS gran/hooke/history physics from rest (LJ units). The recorded kinetic energy and
floor force were produced by this engine and agree with LAMMPS (tests/benchmarks/); a change of
the contact law, the integrator, the list rebuilds or the history carry moves them. Tolerance
1e-6 relative: the run is bitwise reproducible on one machine (tests/engine/
test_reproducibility.py), and 1e-6 leaves room for an ulp of libm or LLVM difference elsewhere
growing through the settle, while a change of the physics shifts these numbers by far more
(the dashpot alone changes the frictionless KE by ~1e-2).

The settle does amplify a change of the order in which forces are summed: when the step became
one fused pass (session 4), these values moved by 13 % (frictionless KE) and 3.3x (frictional KE,
a residual 1e-7 of motion), while from the same settled tile the old and the new code agreed to
1e-15. They were recorded again then; a physics change still moves them by more than 1e-6. Recorded
again in session 9, when the frictionless law took its normal velocity as (dv . dx) / d beside
the square root (another rounding): the frictionless KE moved by 6.6 %, the frictional by 2.2x,
while from one settled tile the two laws agreed to 3e-16 (frictionless KE) and exactly (floor
force; the frictional run, whose law did not change).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import vs_lammps as vl  # noqa: E402  (benchmarks/ is not a package)

from tsunami2d.dem import contacts  # noqa: E402

STEPS = 1000
RTOL = 1e-6
# (kinetic energy, floor force) after STEPS, LJ units; produced by this engine (see above).
RECORDED = {
    False: (0.00010482928407436984, 196.69381706221384),
    True: (4.1677029532063935e-07, 196.27185201470127),
}


@pytest.fixture(scope="module")
def tile() -> vl.Bed:
    return vl.settle(vl.hex_tile(40, 10), steps=16000)


def _run(bed: vl.Bed, frictional: bool, steps: int) -> dict[str, float]:
    s = vl.make_stepper(bed, frictional)
    vl.start(s)
    vl.advance(s, steps, stop_before_drift=True)
    return vl.observables(s)


def test_settled_bed_rests_on_the_floor(tile: vl.Bed) -> None:
    """Frictionless and settled: the side walls carry no vertical load, so the floor carries
    the weight, to the residual motion of the settle (measured 1.5e-3 at this instant; a wrong
    mass, gravity or wall force is off by far more)."""
    obs = _run(tile, False, 1)
    weight = float(np.sum(vl.disc_mass(tile.r))) * vl.GRAVITY
    assert obs["floor_fy"] == pytest.approx(weight, rel=3e-3)


@pytest.mark.parametrize("frictional", [False, True])
def test_bed_regression(tile: vl.Bed, frictional: bool) -> None:
    obs = _run(tile, frictional, STEPS)
    ke, floor = RECORDED[frictional]
    assert obs["ke"] == pytest.approx(ke, rel=RTOL)
    assert obs["floor_fy"] == pytest.approx(floor, rel=RTOL)
    if not frictional:
        assert obs["ke_rot"] == 0.0  # no rotation when the plan has no shear


def _laws(zn: float, zs: float) -> tuple[np.ndarray, ...]:
    t = vl._tables(True, zn, zs)
    return contacts.pack_laws(t.kn, t.ks, t.mu, t.coh, t.zn, t.zs, t.env_n, t.env_sig, t.env_tau)  # type: ignore[attr-defined]


def _pair_force(laws: tuple[np.ndarray, ...], mass_dashpot: bool) -> np.ndarray:
    """Two discs (masses 1 and 3) overlapping by 0.01, approaching at 0.5 and sliding at 0.2:
    the force on the first disc from one call of the pair kernel."""
    x = np.array([0.0, 0.99])
    y = np.zeros(2)
    vx = np.array([0.25, -0.25])
    vy = np.array([0.0, 0.2])
    z = np.zeros(2)
    out = [np.zeros(1) for _ in range(3)]
    acc = [np.zeros(2) for _ in range(4)]
    contacts.disc_pairs(
        x, y, vx, vy, z, np.full(2, 0.5), np.array([1.0, 1.0 / 3.0]), np.zeros(2, np.int32),
        np.array([0, 1, 1]), np.array([1], np.int32), laws, 1.0, 1e-4, True, True, False,
        np.zeros(1), *out, *acc, mass_dashpot,
    )  # fmt: skip
    return np.array([out[0][0], out[1][0], out[2][0]])


def test_mass_dashpot_is_m_eff_gamma() -> None:
    """c = m_eff gamma (LAMMPS) equals the default 2 zeta sqrt(m_eff k) at the zeta that
    makes them equal, in the normal and the shear dashpot; and it is not the default law read
    with the same numbers (so the switch does something)."""
    meff = 1.0 * 3.0 / 4.0
    g_n, g_t = vl.GAMMA_N, vl.GAMMA_T
    f_mass = _pair_force(_laws(g_n, g_t), True)
    zeta_n = g_n * meff / (2.0 * math.sqrt(meff * vl.KN))
    zeta_t = g_t * meff / (2.0 * math.sqrt(meff * vl.KT))
    f_ratio = _pair_force(_laws(zeta_n, zeta_t), False)
    np.testing.assert_allclose(f_mass, f_ratio, rtol=1e-12)
    # The normal force by hand: kn overlap - m_eff gamma_n vn, vn = -0.5 (approach).
    assert -f_mass[0] == pytest.approx(vl.KN * 0.01 + meff * g_n * 0.5, rel=1e-12)
    assert not np.allclose(_pair_force(_laws(g_n, g_t), False), f_mass)


def test_mass_dashpot_against_a_wall_uses_the_disc_mass() -> None:
    """A disc of mass 2 sinking into the floor at 0.3: fn = kn overlap + m gamma_n 0.3."""
    m = 2.0
    corners = np.array([[[-5.0, -1.0], [5.0, -1.0], [5.0, 0.0], [-5.0, 0.0]]])
    fy = np.zeros(1)
    efx, efy, eqx, eqy = (np.zeros(1) for _ in range(4))
    contacts.disc_elements(
        np.zeros(1), np.array([0.49]), np.zeros(1), np.array([-0.3]), np.zeros(1),
        np.array([0.5]), np.array([1.0 / m]), np.zeros(1, np.int32), np.array([0, 1]),
        np.array([0], np.int32), corners, np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1),
        np.zeros(1, np.int32), _laws(vl.GAMMA_N, vl.GAMMA_T), 1.0, 1e-4, True, True, False,
        True, np.zeros(1), efx, efy, eqx, eqy, np.zeros(1), fy, np.zeros(1), np.zeros(1),
        np.zeros(1), True,
    )  # fmt: skip
    assert efy[0] == pytest.approx(vl.KN * 0.01 + m * vl.GAMMA_N * 0.3, rel=1e-12)
    assert fy[0] == efy[0]
