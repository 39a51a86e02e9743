"""Reference cases of solid discs in SPH water (tsunami2d.coupling): a closed tank of still
water with one free disc, and the references it is held to (Newton's third law, Archimedes,
a cylinder's drag law). Shared by tests/sph/test_coupling.py and benchmarks/sph_solids.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tsunami2d.coupling import SphDiscCoupling
from tsunami2d.dem.stepper import Stepper
from tsunami2d.planning.terms import make_plan
from tsunami2d.scene import parse_scene, to_si
from tsunami2d.setup.model import build_model
from tsunami2d.setup.timestep import critical_time_step
from tsunami2d.sph import SphModel, SphParams, sound_speed

G = 9.80665  # the disc model's default gravity, m/s^2; the SPH water is given the same
#: Subcritical drag coefficient of a circular cylinder, Re = 1e4 to 2e5 (White, Fluid
#: Mechanics, 7th ed., Fig. 7.16a: about 1.2): a 0.1 m rock sinking at ~1 m/s in water has
#: Re ~ 1e5.
CYLINDER_DRAG = 1.2


def tank_quads(width: float, top: float, thick: float) -> list[list[tuple[float, float]]]:
    """Bed, left and right walls of a tank [0, width] x [0, top], ``thick`` m thick."""
    return [
        [(-thick, -thick), (width + thick, -thick), (width + thick, 0.0), (-thick, 0.0)],
        [(-thick, 0.0), (0.0, 0.0), (0.0, top), (-thick, top)],
        [(width, 0.0), (width + thick, 0.0), (width + thick, top), (width, top)],
    ]


def disc_in_tank(width: float, depth: float, dp: float, disc: tuple[float, float, float],
                 density: float, speed: float = 1.0) -> SphDiscCoupling:  # fmt: skip
    """A tank (width x depth [m]) of still SPH water of spacing dp [m] with one free disc
    (x, y, r [m]) of ``density`` [kg/m^3], coupled; c0 from the depth and ``speed`` [m/s]
    (the fastest expected, setup.sound_speed)."""
    p = SphParams(dp=dp, c0=sound_speed(G, depth, speed), gravity=(0.0, -G))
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


@dataclass
class Floating:
    """A floating disc's mean draught against Archimedes' (m)."""

    draught: float
    expected: float
    particles: int
    steps: int

    @property
    def error(self) -> float:
        return self.draught / self.expected - 1.0


def floating_disc(dp: float, diameter_over_dp: float, ratio: float = 0.6,
                  t_end: float = 1.5) -> Floating:  # fmt: skip
    """A disc of density ratio x water, D = diameter_over_dp dp, set with its centre on the
    still surface of a tank 6 D wide and 3 D deep; its mean draught over t_end/3 .. t_end [s]
    (the level minus its lowest point) and the draught at which it displaces its weight."""
    r = 0.5 * diameter_over_dp * dp
    width, depth = 6.0 * 2 * r, 3.0 * 2 * r
    c = disc_in_tank(width, depth, dp, (0.5 * width, depth, r), ratio * 1000.0)
    m = c.sph
    area = float(m.fm.sum()) / m.params.rho0
    level = (area + ratio * math.pi * r * r) / width
    ys = []
    while m.t < t_end:
        c.step()
        if m.t > t_end / 3.0:
            ys.append(c.state()["y"][0])
    c.check()
    expected = level - (archimedes_centre(area, width, r, ratio) - r)
    return Floating(level - (float(np.mean(ys)) - r), expected, m.n_fluid, m.n_steps)


def drag_law_speed(r: float, ratio: float, drag: float = CYLINDER_DRAG) -> float:
    """Terminal speed [m/s] of a cylinder (radius r [m], density ratio x water) sinking in
    water: weight less buoyancy = drag, (ratio - 1) rho pi r^2 g = rho C_D r v^2."""
    return math.sqrt(math.pi * r * G * (ratio - 1.0) / drag)
