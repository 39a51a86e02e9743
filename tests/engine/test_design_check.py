"""Design-check summary (tsunami2d.analysis.design_check) against hand calculations.

Synthetic load histories only, no engine run. Each test states its expected value and the
tolerance. Where the code does the same floating-point operations as the hand calculation,
the result is exact and the tolerance is 1e-12 relative (REL).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tsunami2d.analysis.design_check import FORMULAS, NOTE, design_check, time_series

REL = 1e-12  # relative tolerance for exact arithmetic

# A caisson 10 m wide with the water on its left: the loaded face is x = 0 with outward normal
# (-1, 0), the heel (landward toe) is at (10, 0) and the centroid at (5, 5), a 5 m lever arm.
W = 2.0e6  # N/m
MU = 0.6
HEEL = (10.0, 0.0)
CENTROID = (5.0, 5.0)
LEFT = (-1.0, 0.0)  # face normal, water on the left
B = 10.0  # m base width


def _caisson(t, fx, *, fy=None, moment=None, **kw):
    fy = np.zeros_like(fx) if fy is None else fy
    moment = np.zeros_like(fx) if moment is None else moment
    args = dict(heel=HEEL, face_normal=LEFT, weight=W, centroid=CENTROID, base_friction=MU)
    args.update(kw)
    return design_check(t, np.column_stack([fx, fy]), moment, **args)


def test_constant_horizontal_force_sliding_factor_is_mu_w_over_f():
    # F = 5e5 N/m pushing in +x at every instant: FS_s = 0.6 W / F = 2.4 exactly, everywhere.
    t = np.linspace(0.0, 2.0, 21)
    F = 5.0e5
    s = _caisson(t, np.full(t.size, F))
    expected = 0.6 * W / F
    assert s["min_sliding_factor"] == pytest.approx(expected, rel=REL)
    assert expected == pytest.approx(2.4, rel=REL)
    assert s["time_of_min_sliding_factor"] == 0.0  # first instant on ties
    assert s["peak_horizontal_force"] == pytest.approx(F, rel=REL)
    assert s["peak_abs_fx"] == pytest.approx(F, rel=REL)
    # Impulse of a constant force: F * duration = 1e6 N s/m.
    assert s["impulse_horizontal"] == pytest.approx(F * 2.0, rel=REL)
    fs_s, _ = time_series(
        t,
        np.column_stack([np.full(t.size, F), np.zeros(t.size)]),
        np.zeros(t.size),
        heel=HEEL,
        face_normal=LEFT,
        weight=W,
        centroid=CENTROID,
        base_friction=MU,
    )
    np.testing.assert_allclose(fs_s, expected, rtol=REL, atol=0)


def test_triangular_pulse_minimum_at_peak_and_impulse_is_area():
    # F(t) = Fp (1 - |t - 1| / 0.5) on [0.5, 1.5], zero elsewhere, sampled every 0.05 s (the
    # vertices are samples, so the trapezoid rule is exact). Expected: peak Fp at t = 1 s, min
    # FS_s = mu W / Fp = 1.2 at t = 1 s, impulse = area = 0.5 * base * height = 0.5 Fp N s/m.
    t = np.round(np.arange(0.0, 2.0 + 1e-9, 0.05), 12)
    Fp = 1.0e6
    fx = Fp * np.clip(1.0 - np.abs(t - 1.0) / 0.5, 0.0, None)
    s = _caisson(t, fx)
    assert s["peak_horizontal_force"] == pytest.approx(Fp, rel=REL)
    assert s["time_of_peak_horizontal_force"] == pytest.approx(1.0, rel=REL)
    assert s["min_sliding_factor"] == pytest.approx(MU * W / Fp, rel=REL)
    assert s["time_of_min_sliding_factor"] == pytest.approx(1.0, rel=REL)
    # Rounding in the sampled ramp is ~1e-16 per sample: 1e-12 relative still holds.
    assert s["impulse_horizontal"] == pytest.approx(0.5 * 1.0 * Fp, rel=REL)
    # Outside the pulse F_h = 0: the factor is +inf there.
    fs_s, _ = time_series(
        t,
        np.column_stack([fx, np.zeros_like(fx)]),
        np.zeros_like(fx),
        heel=HEEL,
        face_normal=LEFT,
        weight=W,
        centroid=CENTROID,
        base_friction=MU,
    )
    assert np.all(np.isinf(fs_s[t < 0.5]))
    assert np.all(np.isinf(fs_s[t > 1.5]))


def test_overturning_moment_with_known_lever_arm():
    # F = 4e5 N/m in +x acting 3 m above the heel: the ccw moment about the heel is
    # M = -(y - y_h) F = -1.2e6 N m/m; overturning moment M_w = 1.2e6. Resisting moment
    # M_R = W * 5 m = 1e7 N m/m. FS_o = 1e7 / 1.2e6 = 8.333... (1e-12 relative).
    t = np.array([0.0, 1.0])
    F, z = 4.0e5, 3.0
    fx = np.full(2, F)
    s = _caisson(t, fx, moment=np.full(2, -z * F))
    assert s["lever_arm"] == pytest.approx(5.0, rel=REL)
    assert s["resisting_moment"] == pytest.approx(W * 5.0, rel=REL)
    assert s["peak_overturning_moment"] == pytest.approx(z * F, rel=REL)
    assert s["min_overturning_factor"] == pytest.approx(W * 5.0 / (z * F), rel=REL)
    # Same load with the moment recorded about p = (0, 2), 1 m below the load: M_p = -F.
    # Moved to the heel: -F + (0 - 10) * 0 - (2 - 0) F = -3 F, so the same results.
    s2 = _caisson(t, fx, moment=np.full(2, -1.0 * F), moment_point=(0.0, 2.0))
    assert s2["peak_overturning_moment"] == pytest.approx(z * F, rel=REL)
    assert s2["min_overturning_factor"] == pytest.approx(s["min_overturning_factor"], rel=REL)


def test_moment_transfer_uses_vertical_force_lever():
    # A downward load V = 1e5 N/m at x = 2 m (8 m seaward of the heel), recorded about the
    # point p = (2, 0) where its moment is 0. About the heel: M = (2 - 10) * (-V) = 8 V ccw,
    # i.e. a stabilising -8 V in the overturning sense (water on the left: M_w = -M).
    t = np.array([0.0])
    V = 1.0e5
    s = _caisson(t, np.zeros(1), fy=np.full(1, -V), moment=np.zeros(1), moment_point=(2.0, 0.0))
    assert s["peak_overturning_moment"] == pytest.approx(-8.0 * V, rel=REL)
    assert s["min_overturning_factor"] == math.inf  # M_o <= 0: never tips
    assert s["time_of_min_overturning_factor"] is None


def test_hydrostatic_force_for_10_m_depth():
    # 0.5 * 1000 * 9.81 * 10^2 = 490500 N/m (1e-12 relative); ratio 981000 / 490500 = 2.
    t = np.array([0.0, 1.0])
    s = _caisson(t, np.array([0.0, 981000.0]), max_depth=10.0, water_density=1000.0, gravity=9.81)
    assert s["hydrostatic_force"] == pytest.approx(490500.0, rel=REL)
    assert s["ratio_peak_to_hydrostatic"] == pytest.approx(2.0, rel=REL)
    # No depth given: no comparison. Zero depth: force 0, ratio undefined.
    assert _caisson(t, np.ones(2))["hydrostatic_force"] is None
    z = _caisson(t, np.ones(2), max_depth=0.0)
    assert z["hydrostatic_force"] == 0.0 and z["ratio_peak_to_hydrostatic"] is None


def test_uplift_reduces_both_factors():
    # F = 5e5 N/m at 3 m above the heel and U = 5e5 N/m uplift on a 10 m base.
    # FS_s = 0.6 (W - U) / F = 1.8 (was 2.4); FS_o = W * 5 / (3 F + U * 2/3 * 10) with
    # M_U = 5e5 * 20/3 N m/m (all to 1e-12 relative).
    t = np.array([0.0, 1.0])
    F, U, z = 5.0e5, 5.0e5, 3.0
    fx = np.full(2, F)
    m = np.full(2, -z * F)
    dry = _caisson(t, fx, moment=m)
    wet = _caisson(t, fx, moment=m, uplift=np.full(2, U), base_width=B)
    assert wet["min_sliding_factor"] == pytest.approx(0.6 * (W - U) / F, rel=REL)
    assert wet["min_sliding_factor"] < dry["min_sliding_factor"]
    m_u = U * (2.0 / 3.0) * B
    assert wet["inputs"]["uplift_lever_arm"] == pytest.approx(2.0 / 3.0 * B, rel=REL)
    assert wet["min_overturning_factor"] == pytest.approx(W * 5.0 / (z * F + m_u), rel=REL)
    assert wet["min_overturning_factor"] < dry["min_overturning_factor"]
    assert wet["peak_overturning_moment"] == pytest.approx(z * F, rel=REL)  # water only
    assert wet["peak_overturning_moment_total"] == pytest.approx(z * F + m_u, rel=REL)
    assert wet["min_base_normal_force"] == pytest.approx(W - U, rel=REL)


def test_vertical_water_force_down_helps_up_hurts_and_lift_off_gives_zero():
    # FS_s = mu (W - F_y) / F: F_y = -V (down) -> mu (W + V) / F; F_y = +V (up) ->
    # mu (W - V) / F; F_y > W (lift-off) -> 0 (exact).
    t = np.array([0.0])
    F, V = 5.0e5, 4.0e5
    fx = np.full(1, F)
    down = _caisson(t, fx, fy=np.full(1, -V))
    up = _caisson(t, fx, fy=np.full(1, V))
    off = _caisson(t, fx, fy=np.full(1, 1.5 * W))
    assert down["min_sliding_factor"] == pytest.approx(MU * (W + V) / F, rel=REL)
    assert up["min_sliding_factor"] == pytest.approx(MU * (W - V) / F, rel=REL)
    assert off["min_sliding_factor"] == 0.0
    assert off["min_base_normal_force"] == pytest.approx(-0.5 * W, rel=REL)


def test_inclined_face_horizontal_and_normal_components():
    # A face with normal (-0.8, 0.6) loaded by pressure resultant P along -n:
    # F = (0.8 P, -0.6 P). F_h = 0.8 P, F_n = P, N = W + 0.6 P.
    # FS_s = 0.6 (W + 0.6 P) / (0.8 P) (1e-12 relative).
    t = np.array([0.0])
    P = 1.0e6
    s = _caisson(t, np.full(1, 0.8 * P), fy=np.full(1, -0.6 * P), face_normal=(-4.0, 3.0))
    assert s["inputs"]["face_normal"] == pytest.approx([-0.8, 0.6], rel=REL)
    assert s["peak_horizontal_force"] == pytest.approx(0.8 * P, rel=REL)
    assert s["peak_face_normal_force"] == pytest.approx(P, rel=REL)
    assert s["min_sliding_factor"] == pytest.approx(0.6 * (W + 0.6 * P) / (0.8 * P), rel=REL)


def test_face_on_the_right_mirrors_face_on_the_left():
    # Mirror x -> -x: F_x -> -F_x, ccw moment -> -moment, heel and centroid x -> -x, normal
    # (-1, 0) -> (+1, 0). Every summary number must be identical (1e-12 relative).
    t = np.linspace(0.0, 1.0, 11)
    fx = 6.0e5 * np.sin(np.pi * t) ** 2
    fy = -1.0e5 * t
    m = -2.5 * fx + 3.0 * fy  # some moment about the heel
    u = 2.0e5 * t
    pressure = np.outer(fx, [0.5, 0.3, 0.2])
    edges = [0.0, 1.0, 3.0, 6.0]
    common = dict(
        weight=W,
        base_friction=MU,
        uplift=u,
        base_width=B,
        pressure=pressure,
        bin_edges=edges,
        max_depth=8.0,
    )
    left = design_check(
        t, np.column_stack([fx, fy]), m, heel=HEEL, face_normal=LEFT, centroid=CENTROID, **common
    )
    right = design_check(
        t,
        np.column_stack([-fx, fy]),
        -m,
        heel=(-HEEL[0], HEEL[1]),
        face_normal=(1.0, 0.0),
        centroid=(-CENTROID[0], CENTROID[1]),
        **common,
    )
    assert left["inputs"]["landward_direction"] == 1.0
    assert right["inputs"]["landward_direction"] == -1.0
    skip = {"inputs", "formulas", "units", "note", "pressure_at_critical_sliding"}
    for key, value in left.items():
        if key in skip:
            continue
        assert right[key] == pytest.approx(value, rel=REL), key
    assert right["pressure_at_critical_sliding"] == left["pressure_at_critical_sliding"]
    fs_l = time_series(
        t,
        np.column_stack([fx, fy]),
        m,
        heel=HEEL,
        face_normal=LEFT,
        centroid=CENTROID,
        weight=W,
        base_friction=MU,
        uplift=u,
        base_width=B,
    )
    fs_r = time_series(
        t,
        np.column_stack([-fx, fy]),
        -m,
        heel=(-10.0, 0.0),
        face_normal=(1.0, 0.0),
        centroid=(-5.0, 5.0),
        weight=W,
        base_friction=MU,
        uplift=u,
        base_width=B,
    )
    np.testing.assert_allclose(fs_r[0], fs_l[0], rtol=REL, atol=0)
    np.testing.assert_allclose(fs_r[1], fs_l[1], rtol=REL, atol=0)


def test_no_push_gives_infinite_factors():
    # F_x <= 0 with the water on the left pulls the caisson towards the water (or nothing):
    # FS_s = +inf at every instant, no critical time; a pull with a ccw moment of +F z is
    # stabilising (M_w = -F z <= 0): FS_o = +inf.
    t = np.array([0.0, 0.5, 1.0])
    fx = np.array([0.0, -1.0e5, -2.0e5])
    s = _caisson(t, fx, moment=-3.0 * fx)
    assert s["min_sliding_factor"] == math.inf
    assert s["time_of_min_sliding_factor"] is None
    assert s["min_overturning_factor"] == math.inf
    assert s["time_of_min_overturning_factor"] is None
    assert s["peak_horizontal_force"] == 0.0  # largest (least negative) push
    assert s["peak_abs_fx"] == pytest.approx(2.0e5, rel=REL)
    assert s["impulse_horizontal"] == pytest.approx(-0.5 * 0.5 * 1e5 - 0.5 * 0.5 * 3e5, rel=REL)
    fs_s, fs_o = time_series(
        t,
        np.column_stack([fx, np.zeros(3)]),
        -3.0 * fx,
        heel=HEEL,
        face_normal=LEFT,
        weight=W,
        centroid=CENTROID,
        base_friction=MU,
    )
    assert np.all(np.isposinf(fs_s)) and np.all(np.isposinf(fs_o))
    # json writes inf as Infinity and reads it back (non-strict JSON, Python's default).
    assert json.loads(json.dumps(s))["min_sliding_factor"] == math.inf


def test_pressure_distribution_at_critical_sliding_instant():
    # Force 1e5, 4e5, 2e5 N/m at t = 0, 1, 2 s: FS_s is smallest at t = 1 s (row 1). Bins
    # [0, 1], [1, 3], [3, 7] m (heights 1, 2, 4) carry 2e5, 1.2e5, 0.8e5 N/m at row 1:
    # pressures 2e5, 6e4, 2e4 N/m^2 at mid elevations 0.5, 2, 5 m (1e-12 relative).
    t = np.array([0.0, 1.0, 2.0])
    fx = np.array([1.0e5, 4.0e5, 2.0e5])
    pressure = np.array(
        [
            [5.0e4, 3.0e4, 2.0e4],
            [2.0e5, 1.2e5, 0.8e5],
            [1.0e5, 6.0e4, 4.0e4],
        ]
    )
    s = _caisson(t, fx, pressure=pressure, bin_edges=[0.0, 1.0, 3.0, 7.0])
    p = s["pressure_at_critical_sliding"]
    assert s["time_of_min_sliding_factor"] == 1.0
    assert p["instant"] == "min_sliding_factor"
    assert p["time"] == 1.0
    assert p["bin_mid_elevation"] == pytest.approx([0.5, 2.0, 5.0], rel=REL)
    assert p["pressure"] == pytest.approx([2.0e5, 6.0e4, 2.0e4], rel=REL)
    assert p["bin_edges"] == [0.0, 1.0, 3.0, 7.0]


def test_summary_is_json_able_and_states_formulas_and_note():
    t = np.array([0.0, 1.0])
    s = _caisson(t, np.array([0.0, 1.0e5]), pressure=np.ones((2, 1)), bin_edges=[0.0, 2.0])
    back = json.loads(json.dumps(s))
    assert back["min_sliding_factor"] == pytest.approx(s["min_sliding_factor"], rel=REL)
    assert s["note"] == NOTE and "not a design code" in s["note"]
    assert s["formulas"] == FORMULAS
    assert "2/3" in s["formulas"]["uplift_overturning_moment"]
    assert "0.5 * rho * g * h_max^2" in s["formulas"]["hydrostatic_force"]
    assert s["units"]["pressure"] == "N/m^2"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (dict(face_normal=(0.0, 1.0)), "n_x = 0"),
        (dict(uplift=np.zeros(2)), "base_width"),
        (dict(centroid=(12.0, 5.0)), "landward of the heel"),
        (dict(weight=0.0), "weight"),
        (dict(base_friction=-0.1), "base_friction"),
        (dict(pressure=np.ones((2, 2))), "bin_edges"),
        (dict(pressure=np.ones((2, 2)), bin_edges=[0.0, 1.0, 1.0]), "strictly increasing"),
        (dict(max_depth=-1.0), "max_depth"),
    ],
)
def test_bad_inputs_raise(change, match):
    t = np.array([0.0, 1.0])
    with pytest.raises(ValueError, match=match):
        _caisson(t, np.ones(2), **change)


def test_bad_series_raise():
    t = np.array([0.0, 1.0])
    kw = dict(heel=HEEL, face_normal=LEFT, weight=W, centroid=CENTROID, base_friction=MU)
    with pytest.raises(ValueError, match="force must have shape"):
        design_check(t, np.ones(2), np.zeros(2), **kw)
    with pytest.raises(ValueError, match="non-finite"):
        design_check(t, np.full((2, 2), np.nan), np.zeros(2), **kw)
    with pytest.raises(ValueError, match="non-decreasing"):
        design_check(t[::-1], np.ones((2, 2)), np.zeros(2), **kw)
