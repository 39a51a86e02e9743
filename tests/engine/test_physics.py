"""Physics of the engine against exact or analytic results.

Each test states the reference solution and why its tolerance is what it is. Most drive the
:class:`~tsunami2d.dem.stepper.Stepper` directly (a few discs, a few thousand steps); the column and
the energy budget go through :func:`tsunami2d.simulate` and its recorders.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import tsunami2d
from tsunami2d.dem.stepper import Phase, Stepper
from tsunami2d.planning.terms import make_plan
from tsunami2d.scene import parse_scene, to_si
from tsunami2d.setup.model import build_model
from tsunami2d.setup.timestep import critical_time_step

G = 9.80665  # the engine's default (standard) gravity, m/s^2


def make_stepper(scene: dict[str, Any], dt: float | None = None, fraction: float = 0.2) -> Stepper:
    """A Stepper on an SI scene dict; dt defaults to ``fraction`` of the critical step."""
    si = to_si(parse_scene(scene))
    model = build_model(si)
    if dt is None:
        dt = fraction * critical_time_step(model)[0]
    return Stepper(model, make_plan(si), dt)


def in_sorted_order(s: Stepper, values: np.ndarray) -> np.ndarray:
    """Per-disc values given in generation order, re-ordered like the stepper's arrays."""
    return np.asarray(values, dtype=float)[s.gid]


def mat(density: float, kn: float, **kw: Any) -> dict[str, Any]:
    return {"density": density, "normal_stiffness": kn, **kw}


# -- free fall -----------------------------------------------------------------------------------


def test_free_fall_is_exact_leapfrog() -> None:
    """A lone disc under gravity. Leapfrog starting from v(-1/2) = 0 gives
    y_n = y0 - g dt^2 n (n + 1) / 2 exactly (constant force): asserted to 1e-9 relative (only
    rounding remains). Against the continuous y0 - g t^2/2 the half-step start costs
    g dt t / 2 (= O(dt)): asserted with that bound (plus rounding)."""
    y0, dt, n = 10.0, 1e-3, 500  # 0.5 s
    s = make_stepper(
        {
            "materials": {"w": mat(1000.0, 1e6)},
            "bodies": [{"name": "b", "material": "w", "role": "water", "discs": [[0.0, y0, 0.1]]}],
            "run": {"duration": 0.5, "turn_on": {"skip": True}},
        },
        dt=dt,
    )
    ys, vs = [], []
    for _ in range(n):
        s.advance(1)
        ys.append(float(s.y[0]))
        vs.append(float(s.vy[0]))
    k = np.arange(1, n + 1)
    discrete = y0 - G * dt**2 * k * (k + 1) / 2
    np.testing.assert_allclose(ys, discrete, rtol=1e-9, atol=0)
    # v(n + 1/2) = -g dt (n + 1): exact as well.
    np.testing.assert_allclose(vs, -G * dt * k, rtol=1e-9, atol=0)
    t = k * dt
    continuous = y0 - G * t**2 / 2
    assert np.all(np.abs(np.array(ys) - continuous) <= 0.5 * G * dt * t + 1e-9)
    assert s.x[0] == 0.0 and s.vx[0] == 0.0  # nothing acts horizontally


# -- normal restitution --------------------------------------------------------------------------


def no_tension_restitution(zeta: float) -> float:
    """Restitution of the linear spring-dashpot whose force is clipped at zero (the engine's
    law, contacts.py: "a dashpot cannot pull"). The overlap x(t) = v0/wd e^{-zeta w t}
    sin(wd t) holds while k x + c x' > 0; the disc leaves the spring when that force vanishes,
    at wd t* = pi - atan(2 zeta sqrt(1 - zeta^2) / (1 - 2 zeta^2)), and flies free after that,
    so e = -x'(t*) / v0."""
    q = math.sqrt(1.0 - zeta * zeta)
    wt = math.pi - math.atan2(2.0 * zeta * q, 1.0 - 2.0 * zeta * zeta)
    return math.exp(-zeta * wt / q) * abs(math.cos(wt) - zeta / q * math.sin(wt))


@pytest.mark.parametrize("zeta", [0.0, 0.2])
def test_disc_on_element_restitution(zeta: float) -> None:
    """A disc thrown at v0 onto a horizontal element (no gravity, so the impact and rebound
    speeds are exactly the speeds before and after the contact) rebounds at e v0.

    Reference: for zeta = 0, e = 1. For zeta > 0 the textbook linear spring-dashpot value
    exp(-pi zeta / sqrt(1 - zeta^2)) (0.527 for zeta = 0.2) assumes the dashpot may pull at
    the end of the contact; the engine's documented law clips the normal force at zero, for
    which the exact value is :func:`no_tension_restitution` (0.572 for zeta = 0.2). The
    engine follows the clipped law (it is 8.6 % away from the textbook value, beyond any
    discretisation error), so that is the reference. Tolerance: 1 % for zeta = 0 and 2 % for
    zeta = 0.2: dt = 1/50 of the contact duration, and the dashpot sees the velocity half a
    step old (first order in dt: ~1.2 % here)."""
    r, k = 0.1, 1e6  # pair stiffness: two coatings of 2k in series
    s = make_stepper(
        {
            "materials": {"disc": mat(1000.0, 2 * k), "floor": mat(2600.0, 2 * k)},
            "bodies": [
                {"name": "b", "material": "disc", "role": "rock", "discs": [[0.0, r + 0.01, r]]}
            ],
            "elements": [
                {
                    "name": "floor",
                    "material": "floor",
                    "corners": [[-1.0, -0.1], [1.0, -0.1], [1.0, 0.0], [-1.0, 0.0]],
                }
            ],
            "damping": {"local": {"normal": zeta}},
            "run": {"duration": 1.0, "gravity": 0.0, "turn_on": {"skip": True}},
        },
        dt=1.0,  # replaced below, once the mass is known
    )
    m = 1.0 / s.inv_m[0]
    wd = math.sqrt(k / m) * math.sqrt(1.0 - zeta * zeta)
    s.dt = (math.pi / wd) / 50.0
    v0 = 1.0
    s.vy[:] = -v0
    s.advance(int((0.01 / v0 + 3.0 * math.pi / wd) / s.dt))  # approach, contact, fly off
    assert s.vy[0] > 0.0 and s.y[0] > r  # separated and moving up
    e = s.vy[0] / v0
    if zeta == 0.0:
        assert e == pytest.approx(1.0, rel=0.01)
    else:
        assert e == pytest.approx(no_tension_restitution(zeta), rel=0.02)
        # ... and the clipped law rebounds faster than the textbook (tension-capable) law.
        assert e > math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)) * 1.05
    assert abs(s.vx[0]) == 0.0 and s.om[0] == 0.0


# -- two-disc collision --------------------------------------------------------------------------


def test_two_disc_collision_conserves_momentum_and_energy() -> None:
    """Off-centre collision of unequal discs (radii 0.1 and 0.15 m, densities 1000 and 3000:
    masses in ratio 1:6.75), no gravity, no damping. Momentum: the pair force is applied with
    opposite signs to both discs, so the total is conserved up to rounding (1e-12 relative).
    Kinetic energy after separation equals that before within 1e-3 (leapfrog's energy error
    over the contact, with dt = 1/50 of its duration, is O((w dt)^2), ~1e-4 here)."""
    r1, r2, k = 0.1, 0.15, 1e6
    s = make_stepper(
        {
            "materials": {"a": mat(1000.0, 2 * k), "b": mat(3000.0, 2 * k)},
            "bodies": [
                {"name": "p", "material": "a", "role": "water", "discs": [[0.0, 0.0, r1]]},
                {"name": "q", "material": "b", "role": "rock", "discs": [[0.3, 0.02, r2]]},
            ],
            "run": {"duration": 1.0, "gravity": 0.0, "turn_on": {"skip": True}},
        },
        dt=1.0,
    )
    mass = 1.0 / s.inv_m
    meff = 1.0 / s.inv_m.sum()
    s.dt = math.pi * math.sqrt(meff / k) / 50.0
    s.vx[:] = in_sorted_order(s, [1.0, -0.5])
    s.vy[:] = in_sorted_order(s, [0.1, 0.0])

    def momentum() -> np.ndarray:
        return np.array([np.sum(mass * s.vx), np.sum(mass * s.vy)])

    def kinetic() -> float:
        return float(0.5 * np.sum(mass * (s.vx**2 + s.vy**2)))

    p0, k0 = momentum(), kinetic()
    v0 = s.by_gid(s.vx).copy()
    s.advance(int(0.2 / s.dt))
    assert np.hypot(*(s.x[1] - s.x[0], s.y[1] - s.y[0])) > r1 + r2  # separated again
    assert not np.allclose(s.by_gid(s.vx), v0)  # and they did collide
    assert np.linalg.norm(momentum() - p0) <= 1e-12 * np.linalg.norm(p0)
    assert kinetic() == pytest.approx(k0, rel=1e-3)


@pytest.mark.parametrize("switched", [False, True])
def test_two_disc_restitution_with_the_phase_dashpot(switched: bool) -> None:
    """Head-on collision of unequal discs (radii 0.1 and 0.2 m: masses 1:4), no gravity,
    dashpot ratio zeta = 0.2 on m_eff = m1 m2 / (m1 + m2): the relative speed after
    separation is :func:`no_tension_restitution` (0.572) times that before, to 2 % (as for
    the disc on an element: dt = 1/50 of the contact, dashpot velocity half a step old).
    The pair dashpots are computed once per list build and phase (contacts.pair_dashpots):
    ``switched`` builds the stepper with zeta = 0.6 and then sets a phase with 0.2, so a
    coefficient left over from the first phase would rebound at 0.25 instead."""
    r1, r2, k, zeta = 0.1, 0.2, 1e6, 0.2
    s = make_stepper(
        {
            "materials": {"a": mat(1000.0, 2 * k)},
            "bodies": [
                {"name": "p", "material": "a", "role": "rock", "discs": [[0.0, 0.0, r1]]},
                {"name": "q", "material": "a", "role": "rock", "discs": [[0.32, 0.0, r2]]},
            ],
            "damping": {"local": {"normal": 0.6 if switched else zeta}},
            "run": {"duration": 1.0, "gravity": 0.0, "turn_on": {"skip": True}},
        },
        dt=1.0,
    )
    if switched:
        p = s.phase
        s.phase = Phase(p.alpha_global, p.alpha_local, np.full_like(p.zn, zeta), p.zs, True)
    meff = 1.0 / s.inv_m.sum()
    wd = math.sqrt(k / meff) * math.sqrt(1.0 - zeta * zeta)
    s.dt = (math.pi / wd) / 50.0
    s.vx[:] = in_sorted_order(s, [0.5, -0.5])
    s.advance(int((0.02 / 1.0 + 3.0 * math.pi / wd) / s.dt))  # approach, contact, fly off
    gap = abs(s.x[1] - s.x[0]) - (r1 + r2)
    assert gap > 0.0  # separated again
    v = s.by_gid(s.vx)
    e = (v[1] - v[0]) / 1.0
    assert e == pytest.approx(no_tension_restitution(zeta), rel=0.02)


# -- no tension ----------------------------------------------------------------------------------


@pytest.mark.parametrize("gap_over_r", [0.0, 1e-3])
def test_no_force_without_overlap(gap_over_r: float) -> None:
    """Two discs at rest, exactly touching (distance r1 + r2, exactly representable) or 1e-3 r
    apart (inside the neighbour skin, so the pair is listed), no gravity: the contact law has
    no attraction and no tension, so after 100 steps every force is exactly 0 and nothing
    moved (exact comparisons)."""
    r = 0.125
    x2 = 2 * r * (1.0 + 0.5 * gap_over_r)
    s = make_stepper(
        {
            "materials": {"w": mat(1000.0, 1e6)},
            "bodies": [
                {
                    "name": "b",
                    "material": "w",
                    "role": "water",
                    "discs": [[0.0, 0.0, r], [x2, 0.0, r]],
                }
            ],
            "run": {"duration": 1.0, "gravity": 0.0, "turn_on": {"skip": True}},
        }
    )
    assert s.pairs.pair_j.size == 1  # the pair is in the list: the law, not the search, decides
    s.advance(100)
    for a in (s.vx, s.vy, s.om):
        assert np.all(a == 0.0)
    np.testing.assert_array_equal(s.by_gid(s.x), [0.0, x2])
    np.testing.assert_array_equal(s.y, [0.0, 0.0])


@pytest.mark.parametrize(
    ("friction_angle", "energy"), [(None, False), (None, True), (30.0, False), (30.0, True)]
)
def test_dashpot_does_not_act_across_a_gap(friction_angle: float | None, energy: bool) -> None:
    """Two discs closing at 1 m/s across a gap of 0.02 r (listed: inside the skin), normal
    dashpot 0.5 of critical, no gravity. Across the gap kn overlap - cn vn is -2500 + 4950 N:
    positive, so a law that clipped only the sum at zero would push the discs apart before
    they touch. For the 10 steps run (the gap closes in 25) no force acts: both velocities
    stay exactly what they were. Each of the step's pair laws: frictionless (no branch on
    touching), frictional, each with and without the energy books."""
    r, kn = 0.125, 1e6
    gap = 0.02 * r
    water = mat(
        1000.0, kn, **({} if friction_angle is None else {"friction_angle": friction_angle})
    )
    s = make_stepper(
        {
            "materials": {"w": water},
            "bodies": [
                {
                    "name": "b",
                    "material": "w",
                    "role": "water",
                    "discs": [[0.0, 0.0, r], [2 * r + gap, 0.0, r]],
                }
            ],
            "damping": {"local": {"normal": 0.5}},
            "outputs": {"energy": energy},
            "run": {"duration": 1.0, "gravity": 0.0, "turn_on": {"skip": True}},
        },
        dt=1e-4,
    )
    assert s.pairs.pair_j.size == 1
    meff = 0.5 / s.inv_m[0]
    assert 2 * 0.5 * math.sqrt(meff * kn) * 1.0 > kn * gap  # the dashpot would win
    v0 = in_sorted_order(s, [0.5, -0.5])
    s.vx[:] = v0
    s.advance(10)
    np.testing.assert_array_equal(s.vx, v0)
    np.testing.assert_array_equal(s.vy, [0.0, 0.0])
    assert s.x.max() - s.x.min() > 2 * r  # still apart


# -- friction on a slope -------------------------------------------------------------------------


def slope_scene(
    alpha_deg: float, phi_deg: float, r: float = 0.1, length: float = 10.0, start: float = 4.0
) -> tuple[dict[str, Any], np.ndarray]:
    """A disc resting on a long thin element tilted by alpha (rising towards +x); returns the
    scene and the unit vector down the slope. The disc starts ``start`` m up the slope from the
    element's middle, touching it (overlap 1e-6 r)."""
    a = math.radians(alpha_deg)
    up = np.array([math.cos(a), math.sin(a)])
    normal = np.array([-math.sin(a), math.cos(a)])
    p0, p1 = -length / 2 * up, length / 2 * up
    corners = [p0, p1, p1 - 0.1 * normal, p0 - 0.1 * normal]
    c = start * up + r * (1 - 1e-6) * normal
    scene = {
        "materials": {
            "rock": mat(2600.0, 2e7, friction_angle=60.0),
            "base": mat(2600.0, 2e7, friction_angle=phi_deg),
        },
        "bodies": [{"name": "b", "material": "rock", "role": "rock", "discs": [[*c, r]]}],
        "elements": [{"name": "slope", "material": "base", "corners": [list(p) for p in corners]}],
        # Dashpots only damp the bounce of the sudden start; while sliding steadily vn = 0 and
        # the shear dashpot is inside the Coulomb cap, so they do not change the acceleration.
        "damping": {"local": {"normal": 0.3, "shear": 0.3}},
        "run": {"duration": 2.0, "turn_on": {"skip": True}},
    }
    return scene, -up


def track_along(
    s: Stepper, down: np.ndarray, t_end: float, every: int = 20
) -> tuple[np.ndarray, np.ndarray]:
    """Times and the disc's displacement down the slope, sampled every ``every`` steps."""
    ts, us = [], []
    for _ in range(int(t_end / s.dt) // every):
        s.advance(every, stop_before_drift=True)
        ts.append(s.time_of_positions)
        us.append(float(s.x[0] * down[0] + s.y[0] * down[1]))
    return np.array(ts), np.array(us) - us[0]


def fitted_acceleration(t: np.ndarray, u: np.ndarray, t_from: float) -> float:
    keep = t > t_from
    return float(2.0 * np.polyfit(t[keep], u[keep], 2)[0])


@pytest.mark.parametrize("alpha", [20.0, 30.0])
def test_block_on_slope_sticks_below_and_slides_above_friction_angle(alpha: float) -> None:
    """Coulomb friction on an element with phi = 25 deg, on slopes 5 deg below and above it.

    The body must not roll: a free disc rolls down any slope (friction then gives no
    resistance), and a cluster of discs is no rigid block here either, because contacts
    carry no tension (cohesion adds shear strength only): a 3-disc triangle on the slope
    opens its lower contact and 'gears' down the slope (tried). So the block is one disc
    with infinite moment of inertia (its inverse set to 0): it can only slide.

    Below phi it stays: after 1 s of settling it moves < 1e-3 r in the next second (only the
    elastic creep of the shear spring is allowed). Above phi it slides with
    a = g (sin a - cos a tan phi) (0.943 m/s^2): tolerance 10 % on a quadratic fit of the
    displacement after the start-up transient (t > 0.3 s); the discrete result is far closer.
    """
    phi, r = 25.0, 0.1
    scene, down = slope_scene(alpha, phi, r=r)
    s = make_stepper(scene)
    s.inv_i[:] = 0.0  # no rotation: a sliding block
    t, u = track_along(s, down, 2.0)
    assert np.all(s.om == 0.0)
    if alpha < phi:
        one = np.searchsorted(t, 1.0)
        assert abs(u[-1] - u[one]) < 1e-3 * r
        assert abs(u[-1]) < 1e-2 * r  # and the elastic creep itself is small
    else:
        expected = G * (
            math.sin(math.radians(alpha))
            - math.cos(math.radians(alpha)) * math.tan(math.radians(phi))
        )
        assert fitted_acceleration(t, u, 0.3) == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("alpha", [20.0, 60.0])
def test_disc_rolls_down_slope(alpha: float) -> None:
    """A free solid disc (I = m r^2 / 2) on a slope with phi = 25 deg. Where
    tan(alpha) <= 3 tan(phi) it rolls without slipping, a = (2/3) g sin(alpha) (alpha = 20);
    steeper, it rolls and slips, a = g (sin a - cos a tan phi) and the spin grows at
    2 g cos(a) tan(phi) / r (alpha = 60). Tolerance 2 % on fits after the start-up
    transient (the rolling contact's shear spring and the dashpots ring down within 0.3 s)."""
    phi, r = 25.0, 0.1
    scene, down = slope_scene(alpha, phi, r=r, length=12.0, start=5.0)
    s = make_stepper(scene)
    ts, us, oms = [], [], []
    for _ in range(int(1.0 / s.dt) // 20):
        s.advance(20, stop_before_drift=True)
        ts.append(s.time_of_positions)
        us.append(float(s.x[0] * down[0] + s.y[0] * down[1]))
        oms.append(float(s.om[0]))
    t, u, om = np.array(ts), np.array(us), np.array(oms)
    a = math.radians(alpha)
    mu = math.tan(math.radians(phi))
    if math.tan(a) <= 3 * mu:
        assert fitted_acceleration(t, u, 0.3) == pytest.approx(2 / 3 * G * math.sin(a), rel=0.02)
    else:
        assert fitted_acceleration(t, u, 0.3) == pytest.approx(
            G * (math.sin(a) - math.cos(a) * mu), rel=0.02
        )
        keep = t > 0.3
        spin = np.polyfit(t[keep], om[keep], 1)[0]
        # Rolling down towards -x turns the disc counter-clockwise (positive omega).
        assert spin == pytest.approx(2 * G * math.cos(a) * mu / r, rel=0.02)


# -- settled column ------------------------------------------------------------------------------


def test_settled_column_floor_carries_the_weight(tmp_path: Any) -> None:
    """A column of frictionless polydisperse discs in a box (floor and two walls) settled by
    the turn-on: the floor's vertical force on the discs equals their weight (the walls are
    frictionless and vertical, so they carry none of it). Wall forces are per unit width:
    times the 1 m thickness. The turn-on stops at KE/PE < 1e-7, where the residual vibration of
    the (undamped) column changes the floor force by up to ~0.5 % (at the default 1e-5 by
    4-15 %); its time mean carries the weight."""
    w, h, r, thickness = 0.3, 0.5, 0.01, 1.0
    scene = {
        "thickness": thickness,
        "materials": {"water": mat(1000.0, 2e6), "wall": mat(2600.0, 2e6)},
        "bodies": [
            {
                "name": "column",
                "material": "water",
                "role": "water",
                "fill": {
                    "polygon": [[0, 0], [w, 0], [w, h], [0, h]],
                    "radius": r,
                    "packing": "polydisperse",
                    "polydispersity": 0.2,
                },
            }
        ],
        "elements": [
            {
                "name": "floor",
                "material": "wall",
                "corners": [[-0.05, -0.05], [w + 0.05, -0.05], [w + 0.05, 0], [-0.05, 0]],
            },
            {
                "name": "left",
                "material": "wall",
                "corners": [[-0.05, 0], [0, 0], [0, h + 0.2], [-0.05, h + 0.2]],
            },
            {
                "name": "right",
                "material": "wall",
                "corners": [[w, 0], [w + 0.05, 0], [w + 0.05, h + 0.2], [w, h + 0.2]],
            },
        ],
        "run": {"duration": 0.1, "turn_on": {"energy_ratio": 1e-7, "max_time": 5.0}},
        "outputs": {"sample_interval": 0.01, "walls": [{"element": "floor"}]},
    }
    model = build_model(to_si(parse_scene(scene)))
    weight = float(model.mass.sum()) * G
    out = tmp_path / "column.h5"
    summary = tsunami2d.simulate(scene, out=out)
    assert summary.status == "complete" and not summary.warnings  # turn-on converged
    rec = summary.recorders["walls/floor"]
    assert rec["face_normal"] == pytest.approx([0.0, 1.0])
    # Peak force pushing into the floor's top face, per unit width, times the thickness.
    assert rec["peak_normal_force"] * thickness == pytest.approx(weight, rel=0.01)
    floor = tsunami2d.open_result(out).walls["floor"]
    assert len(floor.time) == 11
    # force is the discs' force on the element: the floor pushes the discs up with -force.
    # Momentum balance: the residual vibration averages out, so the time mean carries the
    # weight to 0.3 %, and each sample to 1 % (the vibration amplitude, see the docstring).
    up = -floor.force[:, 1] * thickness
    assert up.mean() == pytest.approx(weight, rel=0.003)
    np.testing.assert_allclose(up, weight, rtol=0.01)
    np.testing.assert_allclose(floor.force_nt[:, 0], -floor.force[:, 1], rtol=1e-12)
    assert np.all(np.abs(floor.force[:, 0]) < 1e-6 * weight)  # symmetric, frictionless


# -- energy --------------------------------------------------------------------------------------


def test_dam_break_conserves_energy(tmp_path: Any) -> None:
    """A 0.2 m x 0.2 m block of water discs released in a 0.8 m box (turn-on skipped), no
    damping, no friction: kinetic + potential + elastic energy is constant. Tolerance 1 % of
    the initial potential energy (above the lowest disc) over 2 s (the recorder's
    max_balance_error_fraction): leapfrog conserves a shadow energy, so the error stays bounded
    at O((w dt)^2) of the elastic energy in the contacts (~0.3 % here) without drift, even
    though the collapse turns ~half of that potential energy into motion."""
    w, h = 0.8, 1.0
    scene = {
        "materials": {"water": mat(1000.0, 5e5), "wall": mat(2600.0, 5e5)},
        "bodies": [
            {
                "name": "block",
                "material": "water",
                "role": "water",
                "fill": {"polygon": [[0, 0], [0.2, 0], [0.2, 0.2], [0, 0.2]], "radius": 0.01},
            }
        ],
        "elements": [
            {
                "name": "floor",
                "material": "wall",
                "corners": [[-0.05, -0.05], [w + 0.05, -0.05], [w + 0.05, 0], [-0.05, 0]],
            },
            {
                "name": "left",
                "material": "wall",
                "corners": [[-0.05, 0], [0, 0], [0, h], [-0.05, h]],
            },
            {
                "name": "right",
                "material": "wall",
                "corners": [[w, 0], [w + 0.05, 0], [w + 0.05, h], [w, h]],
            },
        ],
        "run": {"duration": 2.0, "turn_on": {"skip": True}},
        "outputs": {"sample_interval": 0.01, "energy": True},
    }
    out = tmp_path / "dam.h5"
    summary = tsunami2d.simulate(scene, out=out)
    assert summary.status == "complete"
    assert summary.recorders["energy"]["max_balance_error_fraction"] < 0.01
    e = tsunami2d.open_result(out).energy
    assert e is not None
    total = e.kinetic + e.potential + e.elastic
    assert np.max(np.abs(total - total[0])) < 0.01 * e.potential[0]
    assert np.max(e.kinetic) > 0.2 * e.potential[0]  # the block really collapsed
    assert np.all(e.dissipated == 0.0) and np.all(e.input == 0.0)  # nothing damps or drives
