"""Wall loads at step resolution: the recorder's impulse and peaks against analytic references.

A disc striking a floor loads it for a few milliseconds. The recorder samples every 0.05 s
here, far longer than a contact, so a load read only at the sample instants would miss the
impact entirely. The step loop adds every step's load (tsunami2d.dem.wall_loads), and these tests
check that what is recorded is the impact's physics, not a chance sample of it.
"""

from __future__ import annotations

import importlib.util
import math
from typing import Any

import numpy as np
import pytest

import tsunami2d
from tsunami2d.results.reader import WallForces

G = 9.80665
R, DENSITY, K_PAIR = 0.1, 2650.0, 1e7  # m, kg/m^3, N/m (two coatings of 2 K_PAIR in series)
DROP = 0.2  # m, gap between the disc's bottom and the floor at t = 0
INTERVAL = 0.05  # s


def drop_scene(duration: float, zeta: float) -> dict[str, Any]:
    def mat(density: float) -> dict[str, Any]:
        return {"density": density, "normal_stiffness": 2 * K_PAIR}

    return {
        "materials": {"rock": mat(DENSITY), "floor": mat(2600.0)},
        "bodies": [
            {"name": "b", "material": "rock", "role": "rock", "discs": [[0.0, R + DROP, R]]}
        ],
        "elements": [
            {
                "name": "floor",
                "material": "floor",
                "corners": [[-1.0, -0.1], [1.0, -0.1], [1.0, 0.0], [-1.0, 0.0]],
            }
        ],
        "damping": {"local": {"normal": zeta}, "global": 0.0},
        "run": {"duration": duration, "turn_on": {"skip": True}},
        "outputs": {"sample_interval": INTERVAL, "walls": [{"element": "floor"}]},
    }


def test_impact_peak_is_the_analytic_one(tmp_path: Any) -> None:
    """An undamped disc of mass m dropped from DROP hits the floor at v = sqrt(2 g DROP). With
    the contact spring k and gravity on, its overlap is d(s) = g/w^2 (1 - cos ws) + v/w sin ws
    (w^2 = k/m, s from first touch): the force peaks at m g + sqrt((m g)^2 + m k v^2) when
    tan ws = -v w / g. Tolerance 1 % on the force (about 30 steps per contact: the step
    nearest the peak is within cos(pi/60) ~ 0.1 % of it; the leapfrog's O((w dt)^2) period
    error is smaller) and 3 steps on its time. The sample instants, 0.05 s apart, do not fall
    in the 9 ms contact at all: the peak is found by the step loop."""
    t_touch = math.sqrt(2.0 * DROP / G)
    out = tmp_path / "drop.h5"
    summary = tsunami2d.simulate(drop_scene(t_touch + 0.03, zeta=0.0), out=out)
    m = DENSITY * math.pi * R * R  # kg, unit thickness
    v = math.sqrt(2.0 * G * DROP)
    w = math.sqrt(K_PAIR / m)
    peak = m * G + math.sqrt((m * G) ** 2 + m * K_PAIR * v * v)
    t_peak = t_touch + (math.pi - math.atan(v * w / G)) / w
    rec = summary.recorders["walls/floor"]
    assert rec["peak_normal_force"] == pytest.approx(peak, rel=0.01)
    assert rec["time_of_peak_normal_force"] == pytest.approx(t_peak, abs=3 * summary.dt)
    floor = tsunami2d.open_result(out).walls["floor"]
    assert floor.averaged and floor.peaks is not None
    assert floor.peak_normal == (rec["peak_normal_force"], rec["time_of_peak_normal_force"])
    # No sample instant falls inside the contact: the loads at those instants are all zero ...
    contact = (t_touch, t_touch + math.pi / w)
    assert not np.any((floor.time > contact[0]) & (floor.time < contact[1]))
    # ... while the interval means carry the contact (the mean of a half sine over 0.05 s).
    assert floor.force_nt[:, 0].max() > 0.1 * peak
    if importlib.util.find_spec("matplotlib") is not None:  # the figure draws both
        from tsunami2d.analysis.plot import plot_result

        names = [p.name for p in plot_result(tsunami2d.open_result(out), tmp_path / "fig")]
        assert "wall_forces.png" in names


def test_floor_impulse_is_the_momentum_theorem(tmp_path: Any) -> None:
    """A damped disc dropped onto the floor bounces and comes to rest. It starts and ends at
    rest, so the floor's impulse over the run equals the weight times the duration, m g T
    (momentum theorem; the leapfrog applies each step's force for exactly dt, so the recorder's
    sum of the steps' forces is exact). Residuals: the first half-kick (v = -g dt/2 at t = 0,
    a relative 1e-4 here) and the disc's remaining velocity at T (far smaller): tolerance
    2e-4. The samples' trapezoid would count only the resting part and miss every bounce."""
    duration = 2.0
    out = tmp_path / "rest.h5"
    summary = tsunami2d.simulate(drop_scene(duration, zeta=0.3), out=out)
    m = DENSITY * math.pi * R * R
    floor = tsunami2d.open_result(out).walls["floor"]
    # Every row after the first is the mean of the steps of one whole interval.
    assert np.allclose(np.diff(floor.time), INTERVAL, rtol=1e-9)
    assert floor.impulse_normal == pytest.approx(m * G * duration, rel=2e-4)
    assert summary.recorders["walls/floor"]["impulse_normal"] == floor.impulse_normal
    # The bounces: the floor is loaded first when the disc lands.
    t_touch = math.sqrt(2.0 * DROP / G)
    t_first = summary.recorders["walls/floor"]["time_of_first_load"]
    assert t_first == pytest.approx(t_touch, abs=2 * summary.dt)
    # Window impulses add up; a window inside the resting phase carries the weight alone.
    t = floor.time
    total = floor.impulse("normal", t[0], 1.0) + floor.impulse("normal", 1.0, t[-1])
    assert total == pytest.approx(floor.impulse_normal, rel=1e-12)
    assert floor.impulse("normal", 1.5, 1.9) == pytest.approx(m * G * 0.4, rel=1e-4)


def test_interval_means_integrate_as_constants() -> None:
    """The reader integrates averaged rows as constants over their intervals (row 0 an
    instant): exact arithmetic, asserted to rounding."""
    t = np.array([0.0, 0.1, 0.2, 0.3])
    fn = np.array([99.0, 1.0, 2.0, 4.0])  # row 0, the instant, has no duration
    w = WallForces(
        time=t, force=np.zeros((4, 2)), force_nt=np.stack([fn, np.zeros(4)], 1),
        moment=np.zeros(4), moment_point=np.zeros(2), face_normal=np.array([0.0, 1.0]),
        averaged=True,
    )  # fmt: skip
    assert w.impulse_normal == pytest.approx(0.1 * (1.0 + 2.0 + 4.0), rel=1e-12)
    assert w.impulse("normal", 0.05, 0.25) == pytest.approx(0.05 * 1 + 0.1 * 2 + 0.05 * 4)
    assert w.impulse("normal", 0.3, 0.5) == 0.0
