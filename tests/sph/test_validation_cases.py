"""The disc-water reference cases of tsunami2d.analysis.validation run with SPH water
(``model="sph"``: the same geometry, the same measurement), so that docs/accuracy.md sets the
two water models side by side. Coarse here; benchmarks/accuracy_cost.py sweeps them finer."""

from __future__ import annotations

import math
import pathlib
from typing import Any

import numpy as np
import pytest

import tsunami2d
from tsunami2d.analysis import validation as V
from tsunami2d.results.reader import Result


def run(scene: dict[str, Any], tmp_path: pathlib.Path) -> Result:
    out = tmp_path / "case.h5"
    s = tsunami2d.simulate(scene, out=out)
    assert s.status == "complete"
    return tsunami2d.open_result(out)


def test_sph_basin_passes_the_hydrostatic_thrust(tmp_path: pathlib.Path) -> None:
    """Basin 4 m deep, 8 m wide, H/dp = 20, 1 s. Reference: 1/2 rho g h^2 per unit width and
    rho g (h - y) per height bin. Tolerances: thrust within 1 % (the issue asks 2 % at
    H/dp = 40; measured 1.0022 here, 1.0006 at 40); the worst bin wholly in the water within
    0.1 rho g h (measured 0.063 here, 0.025 at 40: the wall particles' push is the pressure
    smoothed over the kernel's 2h, which overshoots in the bin below the free surface).
    Disc water in the same basin: 0.89-1.03, docs/accuracy.md."""
    m = V.measure_hydrostatics(run(V.hydrostatic_basin(model="sph", depth_over_dp=20), tmp_path))
    assert abs(m.thrust_ratio - 1.0) < 0.01, m
    assert m.profile_error < 0.1, m
    assert abs(m.depth / 4.0 - 1.0) < 1e-3, m  # no particle sank into the bed


@pytest.mark.xfail(strict=True, reason="not met: free-slip SPH runs ahead of the experiment")
def test_sph_dam_break_front_against_martin_moyce_n2_2(tmp_path: pathlib.Path) -> None:
    """Martin & Moyce's own column (n^2 = 2, a / dp = 10, H/dp = 20), the disc case's bulk
    front over their ten points (T up to 6.3). Target: RMS 0.1 a (the issue's figure for the
    front). Not met: measured 0.256 a here and 0.472 a at a / dp = 20; the error grows with
    resolution because the experiment's front is slowed by its bed, which free-slip SPH with
    vanishing artificial viscosity is not (docs/sph.md). Disc water: 0.15 a at a / r = 20."""
    m = V.measure_dam_break(run(V.dam_break(model="sph", width_over_dp=10), tmp_path))
    assert m.rms_error < 0.1, m.rms_error


@pytest.mark.slow
def test_sph_long_wave_travels_at_the_simple_wave_speed(tmp_path: pathlib.Path) -> None:
    """A piston pushes 0.5 h over 10 sqrt(h/g) into water h = 1 m deep (h/dp = 10, channel 20 h,
    gauges at 5 h and 15 h): the half-height point of the wave travels at the shallow-water
    simple-wave speed 3 sqrt(g (h + eta)) - 2 sqrt(g h) (Stoker 1957; sqrt(g h) for a small
    wave) within 3 % (the issue's tolerance). Measured: 1.035 sqrt(g h) against the simple
    wave's 1.063 (-2.6 %; -1.9 % in a 40 h channel with gauges at 10 h and 30 h); disc water
    1.39-3.15, not met."""
    scene = V.celerity_channel(model="sph", depth_over_dp=10, length_over_depth=20,
                               gauges=(5.0, 15.0))  # fmt: skip
    m = V.measure_celerity(run(scene, tmp_path))
    assert abs(m.speed_ratio / m.reference_ratio - 1.0) < 0.03, m


def test_the_solitary_beach_builds_with_sph_water() -> None:
    """The run-up flume with SPH water is a valid scene (benchmarks/runup_synolakis.py --sph
    runs it: too long for the suite): SPH planned, the walls thick enough for the kernel, the
    estimate's particle count that of the water polygon's area."""
    from tsunami2d.analysis import validation_runup as R

    scene = tsunami2d.parse_scene(R.solitary_beach(model="sph", depth_over_dp=10))
    assert tsunami2d.plan(scene)["sph_water"]
    e = tsunami2d.estimate(scene)
    assert 1700 < e.n_sph_particles < 1900  # measured 1808 (1708 kept after the dp/2 clearance)


def test_linear_theory_of_an_uplift_copies_a_wide_rapid_uplift() -> None:
    """uplift_linear_theory (Hammack 1973's linear solution, the reference of
    benchmarks/sph_fault.py): a segment 40 depths wide rising in 1 % of its transit time
    leaves the surface a copy of itself at the end of the rise: the uplift over the segment
    (0.9999 of it at the centre and 1.5 m off it) and nothing 1 m beyond its edge, to 0.1 %
    of the uplift."""
    from tsunami2d.analysis import validation_sph as S

    c = math.sqrt(9.80665 * 0.1)
    rise = 0.01 * 4.0 / c
    t = np.array([rise])
    for x, expected in ((0.0, 0.01), (1.5, 0.01), (3.0, 0.0)):
        eta = float(S.uplift_linear_theory(x, t, 0.1, 4.0, 0.01, rise)[0])
        assert eta == pytest.approx(expected, abs=1e-5), (x, eta)
