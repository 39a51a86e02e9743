"""Dam break (Marrone et al. 2011 set-up) against Martin & Moyce 1952 and Buchner 2002."""

from __future__ import annotations

import numpy as np
import pytest

from tsunami2d.analysis import validation_sph as cases


@pytest.fixture(scope="module")
def run20() -> dict[str, np.ndarray]:
    m = cases.dam_break(h_over_dp=20)
    r = cases.run_dam_break(m, tau_end=7.0)
    r["dp"] = np.array(m.params.dp)
    return r


def test_surge_front_against_martin_moyce(run20: dict[str, np.ndarray]) -> None:
    """Reference: Martin & Moyce 1952, n^2 = 2, PySPH db_exp_data.py digitisation, Z = x/a
    against T = t sqrt(2g/a) = t sqrt(g/H) with a = 2H (cases.py). RMS error in Z over the
    6 data points before the wall (Z < 2.683) < 0.1. H/dp = 20."""
    rms = cases.front_rms(run20["tau"], run20["z"])
    assert rms < 0.1, rms


def test_p1_impact_time_and_plateau(run20: dict[str, np.ndarray]) -> None:
    """Reference: Buchner 2002 P1 (right wall, y = 0.2 H; PySPH db_exp_data.py): impact
    (p first above 0.15 rho g H) at t sqrt(g/H) = 2.49, within 5 %; quasi-static plateau, mean
    p/(rho g H) over t sqrt(g/H) in [3.5, 5], within [0.45, 0.7] (Buchner: 0.54). H/dp = 20."""
    tau_imp = cases.impact_tau(run20["tau"], run20["p1"])
    assert abs(tau_imp / cases.BUCHNER_P1_IMPACT_TAU - 1.0) < 0.05, tau_imp
    sel = (run20["tau"] > 3.5) & (run20["tau"] < 5.0)
    plateau = float(np.mean(run20["p1"][sel]))
    assert 0.45 <= plateau <= 0.7, plateau


def test_energy_balance(run20: dict[str, np.ndarray]) -> None:
    """Reference: energy conservation of the semi-discrete equations: kinetic + potential +
    compression energy + cumulative viscous and diffusive losses - energy given by the walls
    stays within 1 % of its initial value up to t sqrt(g/H) = 7 (the violent impact included)."""
    b = run20["balance"]
    assert np.max(np.abs(b / b[0] - 1.0)) < 0.01


def test_no_wall_crossing(run20: dict[str, np.ndarray]) -> None:
    """Reference: impermeable walls. At every sampled time (every 0.02 t sqrt(g/H), wall impact
    and run-up included) no fluid particle is more than 0.25 dp inside a wall quad. Strictly
    "no particle inside a quad" is NOT met: a particle squeezed into the concave bed/right-wall
    corner sits up to 0.17 dp inside (measured, docs/sph.md); 0.5 dp would put it beyond the
    first layer of wall particles."""
    assert float(np.max(run20["pen"])) < 0.25 * float(run20["dp"])


@pytest.mark.slow
def test_dam_break_h_over_dp_30() -> None:
    """Same references and tolerances as above at H/dp = 30 (front RMS < 0.1, impact within
    5 % of 2.49, plateau in [0.45, 0.7], energy within 1 %, penetration < 0.25 dp)."""
    m = cases.dam_break(h_over_dp=30)
    r = cases.run_dam_break(m, tau_end=5.0)
    assert cases.front_rms(r["tau"], r["z"]) < 0.1
    assert abs(cases.impact_tau(r["tau"], r["p1"]) / cases.BUCHNER_P1_IMPACT_TAU - 1.0) < 0.05
    sel = (r["tau"] > 3.5) & (r["tau"] < 5.0)
    assert 0.45 <= float(np.mean(r["p1"][sel])) <= 0.7
    assert np.max(np.abs(r["balance"] / r["balance"][0] - 1.0)) < 0.01
    assert float(np.max(r["pen"])) < 0.25 * m.params.dp
