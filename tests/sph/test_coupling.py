"""Solid discs in SPH water (tsunami2d.coupling): momentum, buoyancy, scenes.

Each test builds the disc model's Stepper from a scene dict (the disc bodies and the tank's
elements) and the SphModel around the disc, as `tsunami2d.run.sph_solids` does for a run.
"""

from __future__ import annotations

import copy
import math
import pathlib
from typing import Any

import numba
import numpy as np
import pytest
from pydantic import ValidationError

import tsunami2d
from tsunami2d.coupling import SphDiscCoupling
from tsunami2d.dem.stepper import Stepper
from tsunami2d.planning.terms import make_plan
from tsunami2d.scene import parse_scene, to_si
from tsunami2d.setup.model import build_model
from tsunami2d.setup.timestep import critical_time_step
from tsunami2d.sph import SphModel, SphParams, sound_speed

G = 9.80665  # the disc model's default gravity; the SPH water is given the same


def tank_quads(width: float, top: float, thick: float) -> list[list[tuple[float, float]]]:
    """Bed, left and right walls of a tank [0, width] x [0, top], ``thick`` m thick."""
    return [
        [(-thick, -thick), (width + thick, -thick), (width + thick, 0.0), (-thick, 0.0)],
        [(-thick, 0.0), (0.0, 0.0), (0.0, top), (-thick, top)],
        [(width, 0.0), (width + thick, 0.0), (width + thick, top), (width, top)],
    ]


def coupled(width: float, depth: float, dp: float, disc: tuple[float, float, float],
            density: float) -> SphDiscCoupling:  # fmt: skip
    """A tank of still SPH water (spacing dp) with one free disc (x, y, r [m]) of ``density``."""
    p = SphParams(dp=dp, c0=sound_speed(G, depth, 1.0), gravity=(0.0, -G))
    quads = tank_quads(width, 2.0 * depth, p.n_layers * dp)
    scene = {
        "materials": {"solid": {"density": density, "normal_stiffness": 1e8},
                      "wall": {"density": 2600.0, "normal_stiffness": 1e8}},
        "bodies": [{"name": "solid", "material": "solid", "role": "rock", "discs": [list(disc)]}],
        "elements": [{"name": f"e{i}", "material": "wall", "corners": [list(c) for c in q]}
                     for i, q in enumerate(quads)],
        "run": {"duration": 1.0, "turn_on": {"skip": True}},
    }  # fmt: skip
    si = to_si(parse_scene(scene))
    model = build_model(si)
    s = Stepper(model, make_plan(si), 0.2 * critical_time_step(model)[0])
    water = [(0.0, 0.0), (width, 0.0), (width, depth), (0.0, depth)]
    m = SphModel.from_polygons(p, [water], quads, discs=np.array([disc]))
    return SphDiscCoupling(m, s, np.array([0]))


def test_a_sinking_disc_exchanges_momentum_with_the_water_exactly() -> None:
    """Reference: Newton's third law. A disc twice as dense as water sinks from rest in a
    closed tank (D = 8 dp) for 0.2 s without touching a wall. The total momentum of water and
    disc changes by the impulse of gravity on both plus that of the tank's walls on the water
    (summed over the steps from SphModel.quad_loads at the state each step starts from, the
    forces the fluid pass applies). Tolerance: 1 % of the disc's weight impulse m g T. The
    pair forces are equal and opposite, so what remains is the fluid's Verlet scheme, whose
    two leapfrog sequences each take 2 dt a per step (measured 0.1-0.2 % at dp = 0.01)."""
    c = coupled(0.6, 0.4, 0.02, (0.3, 0.2, 0.08), 2000.0)
    m = c.sph
    mass_water = float(m.fm.sum()) * c.thickness
    mass_disc = 1.0 / float(c.dem.inv_m[0])
    p0 = c.momentum()
    walls = np.zeros(2)
    while m.t < 0.2:
        loads = m.quad_loads()  # the water on the quads, N/m, at the state of this step
        dt = c.step()
        walls -= loads[: m.nq, :2].sum(axis=0) * dt * c.thickness
    c.check()
    gravity = np.array([0.0, -(mass_water + mass_disc) * G * m.t])
    err = c.momentum() - p0 - gravity - walls
    scale = mass_disc * G * m.t
    v = c.state()["v"][0]
    assert v[1] < -0.2  # it sinks (free fall would give -2 m/s; buoyancy and added mass)
    assert np.all(np.abs(err) < 0.01 * scale), (err, scale)
    assert c.impulse[0, 1] > 0.0  # the water holds it up


def test_a_coupled_run_is_bitwise_the_same_on_one_and_two_threads() -> None:
    """Determinism: the SPH passes and the disc model each sum in a fixed order; the coupling
    adds serial sums only (the loads per disc), so the disc and the water end bit for bit
    alike on 1 and 2 threads."""
    before = numba.get_num_threads()
    out = []
    try:
        for nt in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(nt)
            c = coupled(0.6, 0.4, 0.02, (0.3, 0.2, 0.08), 2000.0)
            for _ in range(150):
                c.step()
            out.append((c.state()["y"].copy(), c.sph.positions_in_initial_order()[1].copy()))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(out[0][0], out[1][0])
    assert np.array_equal(out[0][1], out[1][1])


def segment_below(z: float, r: float) -> float:
    """Area [m^2] of a disc of radius r below a line z above its centre."""
    z = max(-r, min(r, z))
    return r * r * (math.pi - math.acos(z / r)) + z * math.sqrt(r * r - z * z)


def archimedes_centre(area_water: float, width: float, r: float, ratio: float) -> float:
    """Centre height [m] of a disc (radius r, density ratio to water < 1) floating in a tank
    of the given width holding area_water of water: the level y_s = (A_w + ratio pi r^2) / W
    and the disc's immersed area ratio pi r^2 below it (bisection on the segment area)."""
    level = (area_water + ratio * math.pi * r * r) / width
    lo, hi = -r, r
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if segment_below(mid, r) < ratio * math.pi * r * r:
            lo = mid
        else:
            hi = mid
    return level - 0.5 * (lo + hi)


@pytest.mark.slow
def test_a_light_disc_floats_at_its_archimedes_draught() -> None:
    """Reference: Archimedes. A disc of density 600 kg/m^3 (D = 8 dp) set on the surface of
    still water (its centre at the still level, above its floating position: the water it
    displaces raises the level) bobs and floats; over 0.5-1.5 s (two heave periods) its mean
    draught (the level minus its lowest point) is within 5 % (the issue's tolerance) of the
    draught at which its weight equals the water it displaces. Measured: -1.4 % at D = 10 dp,
    the SPH surface sitting dp/2 above the top particles' centres and the disc's wall face at
    its rim."""
    width, depth, dp, r, ratio = 0.5, 0.25, 0.0125, 0.05, 0.6
    c = coupled(width, depth, dp, (0.25, depth, r), ratio * 1000.0)
    m = c.sph
    area = float(m.fm.sum()) / m.params.rho0
    y_eq = archimedes_centre(area, width, r, ratio)
    level = (area + ratio * math.pi * r * r) / width
    ys = []
    while m.t < 1.5:
        c.step()
        if m.t > 0.5:
            ys.append(c.state()["y"][0])
    c.check()
    draught = level - (float(np.mean(ys)) - r)
    expected = level - (y_eq - r)
    assert draught == pytest.approx(expected, rel=0.05), (draught, expected)


# -- through a scene -------------------------------------------------------------------------


def rock_in_tank(dp: float = 0.02, radius: float = 0.05) -> dict[str, Any]:
    """Still SPH water 0.6 m x 0.3 m and a rock disc dropped into it from 0.1 m above."""
    return {
        "name": "rock_in_tank",
        "materials": {"water": {"density": 1000.0},
                      "rock": {"density": 2650.0, "normal_stiffness": 1e8},
                      "wall": {"density": 2600.0, "normal_stiffness": 1e8}},
        "bodies": [
            {"name": "water", "material": "water", "role": "water", "model": "sph",
             "sph": {"spacing": dp}, "fill": {"polygon": [[0, 0], [0.6, 0], [0.6, 0.3], [0, 0.3]]}},
            {"name": "rock", "material": "rock", "role": "rock", "hold_during_turn_on": True,
             "discs": [[0.3, 0.4, radius]]},
        ],
        "elements": [{"name": n, "material": "wall", "corners": [list(p) for p in q]}
                     for n, q in zip(("bed", "left", "right"), tank_quads(0.6, 0.8, 0.1),
                                     strict=True)],
        "disturbances": [{"kind": "release", "bodies": ["rock"], "time": 0.0}],
        "run": {"duration": 0.4},
        "outputs": {"sample_interval": 0.02, "walls": [{"element": "left"}],
                    "gauges": {"x": [0.1]}, "frames": {"interval": 0.05, "velocity": True}},
    }  # fmt: skip


def test_discs_narrower_than_the_kernel_support_are_refused_at_their_field() -> None:
    """A disc 2 dp across in water of h = 2 dp (support 4 dp): the water would see through it."""
    scene = rock_in_tank(dp=0.02, radius=0.02)
    with pytest.raises(ValidationError) as info:
        tsunami2d.parse_scene(scene)
    errors = info.value.errors()
    locs = [".".join(str(p) for p in e["loc"]) for e in errors]
    assert "bodies.1.discs.0" in locs, locs
    assert "support" in str(info.value) and "sph.spacing" in str(info.value)
    disc_water = copy.deepcopy(rock_in_tank())
    disc_water["bodies"][1]["role"] = "water"
    with pytest.raises(ValidationError, match="one water model"):
        tsunami2d.parse_scene(disc_water)


def test_a_rock_dropped_into_sph_water_through_simulate(tmp_path: pathlib.Path) -> None:
    """A rock released 0.1 m above still water falls (free fall: 1.4 m/s at the surface),
    enters and slows in the water, and the run records the SPH and disc frames. References:
    free fall before entry (at 0.05 s, within 0.1 %: the rock is 4 dp above the water, just
    beyond the kernel's reach; at 0.1 s, touching, it is 0.4 % behind), and a wave at the
    gauge (the surface there rises above still water: 6 cm measured)."""
    out = tmp_path / "rock.h5"
    plan = tsunami2d.plan(tsunami2d.parse_scene(rock_in_tank()))
    assert plan["sph_disc_coupling"] and plan["sph_water"]
    summary = tsunami2d.simulate(rock_in_tank(), out)
    assert summary.status == "complete" and summary.n_discs == 1
    r = tsunami2d.open_result(out)
    assert r.frames is not None and r.frames.sph_position is not None
    pos = r.frames.position[:, 0, :]
    t = r.frames.time
    k = int(np.argmin(np.abs(t - 0.05)))
    assert pos[k, 1] == pytest.approx(0.4 - 0.5 * G * t[k] ** 2, rel=1e-3)
    assert pos[-1, 1] < 0.25  # in the water
    fall = 0.4 - 0.5 * G * t[-1] ** 2  # where free fall would have taken it
    assert pos[-1, 1] > fall + 0.05  # the water slowed it
    assert r.gauges is not None
    assert np.nanmax(r.gauges.elevation[:, 0]) > 0.005
