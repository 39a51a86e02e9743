"""Setup: an SI scene becomes flat arrays (structure of arrays) of zones and material tables.

Contract: :func:`build_model` is pure numpy, run once per analysis. Disc mass m = rho pi r^2 t and
inertia I = m r^2 / 2 (a solid disc of thickness t); elements are kinematic convex quads stored
counter-clockwise. Pair tables are (nm, nm) over one material index space shared by discs and
elements; a pair's springs are the two coatings in series, its friction and cohesion the weaker
of the two unless a pair override says otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .geometry import orient_ccw
from .scene.packing import fill_polygon
from .scene.schema import ROLE_CODES, Scene
from .units import STANDARD_GRAVITY

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]


@dataclass
class PairTables:
    """Contact properties per material pair (SI): springs N/m, cohesion Pa, friction tan(phi)."""

    kn: F64
    ks: F64
    mu: F64
    coh: F64
    zn: F64
    zs: F64
    env_n: NDArray[np.int64]
    env_sig: F64
    env_tau: F64


@dataclass
class Model:
    """The zones of one analysis, SI. Disc arrays are in generation order (gid = index)."""

    x: F64
    y: F64
    r: F64
    mass: F64
    inertia: F64
    mat: I32
    body: I32
    role: NDArray[np.int8]
    held: NDArray[np.bool_]
    corners: F64  # (ne, 4, 2), counter-clockwise
    emat: I32
    element_names: list[str]
    body_names: list[str]
    material_names: list[str]
    tables: PairTables
    gravity: float
    thickness: float
    bodies_of_role: dict[str, list[int]] = field(default_factory=dict)
    element_unit_weight: F64 = field(default_factory=lambda: np.zeros(0))  # N/m^3
    body_density: list[float] = field(default_factory=list)  # kg/m^3

    @property
    def n_discs(self) -> int:
        return int(self.x.size)

    @property
    def n_elements(self) -> int:
        return int(self.corners.shape[0])


def _stiffness(mat: object, thickness: float) -> tuple[float, float]:
    kn = mat.normal_stiffness  # type: ignore[attr-defined]
    if kn is None:
        kn = mat.bulk_modulus * thickness  # type: ignore[attr-defined]
    ks = mat.shear_stiffness  # type: ignore[attr-defined]
    if ks is None:
        g = mat.shear_modulus  # type: ignore[attr-defined]
        ks = g * thickness if g is not None else kn
    return float(kn), float(ks)


def _series(a: float, b: float) -> float:
    return a * b / (a + b) if a > 0 and b > 0 else 0.0


def pair_tables(scene: Scene) -> tuple[list[str], PairTables]:
    """Material names (the index space) and their pair tables, from an SI scene."""
    names = list(scene.materials)
    nm = len(names)
    kn = np.zeros((nm, nm))
    ks = np.zeros((nm, nm))
    mu = np.zeros((nm, nm))
    coh = np.zeros((nm, nm))
    zn = np.full((nm, nm), scene.damping.local.normal)
    zs = np.full((nm, nm), scene.damping.local.shear)
    env_n = np.zeros((nm, nm), np.int64)
    env_sig = np.zeros((nm, nm, 8))
    env_tau = np.zeros((nm, nm, 8))
    mats = [scene.materials[n] for n in names]
    springs = [_stiffness(m, scene.thickness) for m in mats]
    for a in range(nm):
        for b in range(nm):
            ma, mb = mats[a], mats[b]
            kn[a, b] = _series(springs[a][0], springs[b][0])
            ks[a, b] = _series(springs[a][1], springs[b][1])
            mu[a, b] = math.tan(math.radians(min(ma.friction_angle, mb.friction_angle)))
            coh[a, b] = min(ma.cohesion, mb.cohesion)
            env = ma.envelope if ma.envelope is not None else mb.envelope
            if env is not None:
                env_n[a, b] = len(env)
                env_sig[a, b, : len(env)] = [p[0] for p in env]
                env_tau[a, b, : len(env)] = [p[1] for p in env]
    for p in scene.pairs:
        a, b = names.index(p.materials[0]), names.index(p.materials[1])
        for i, j in ((a, b), (b, a)):
            if p.friction_angle is not None:
                mu[i, j] = math.tan(math.radians(p.friction_angle))
                env_n[i, j] = 0
            if p.cohesion is not None:
                coh[i, j] = p.cohesion
                env_n[i, j] = 0
            if p.normal_damping is not None:
                zn[i, j] = p.normal_damping
            if p.shear_damping is not None:
                zs[i, j] = p.shear_damping
    return names, PairTables(kn, ks, mu, coh, zn, zs, env_n, env_sig, env_tau)


def _density(mat: object, gravity: float) -> float:
    rho = mat.density  # type: ignore[attr-defined]
    if rho is None:
        rho = mat.unit_weight / gravity  # type: ignore[attr-defined]
    return float(rho)


def scene_gravity(scene: Scene) -> float:
    """Gravity of an SI scene, m/s^2."""
    return scene.run.gravity if scene.run.gravity is not None else STANDARD_GRAVITY["SI"]


def build_model(
    scene: Scene,
    *,
    settle_fills: bool = True,
    progress: Callable[[Any], None] | None = None,
    wall0: float | None = None,
) -> Model:
    """Zones and tables of an SI scene (``scene.units == "SI"``). ``settle_fills=False``
    leaves 'fluid' fills loose and topped up, unsettled (cheap; for cost estimates).
    ``progress`` receives :class:`tsunami2d.run.Progress` with phase "fill" while a fluid
    fill settles (``wall0``: the perf_counter origin of its wall times)."""
    if scene.units != "SI":
        raise ValueError("build_model needs an SI scene; convert it with tsunami2d.scene.to_si")
    g = scene_gravity(scene)
    mat_names, tables = pair_tables(scene)
    xs, ys, rs, mats, bodies, roles, held, locked = [], [], [], [], [], [], [], []
    for b_idx, body in enumerate(scene.bodies):
        if body.fill is not None:
            f = body.fill
            if f.radius is None:
                raise ValueError(f"bodies.{b_idx}.fill.radius is unset: build from to_si(scene)")
            if f.packing == "fluid":
                from .fill import fluid_fill

                x, y, r = fluid_fill(
                    np.asarray(f.polygon, dtype=float),
                    f.radius,
                    material=scene.materials[body.material].model_dump(exclude_none=True),
                    gravity=g,
                    thickness=scene.thickness,
                    polydispersity=f.polydispersity,
                    seed=f.seed,
                    clearance=f.clearance,
                    settle=settle_fills,
                    progress=progress,
                    wall0=wall0,
                )
            elif f.packing == "random":
                from .fill import random_fill

                body_mat = scene.materials[body.material]
                x, y, r = random_fill(
                    np.asarray(f.polygon, dtype=float),
                    f.radius,
                    polydispersity=f.polydispersity,
                    seed=f.seed,
                    clearance=f.clearance,
                    density=_density(body_mat, g),
                )
            else:
                x, y, r = fill_polygon(
                    np.asarray(f.polygon, dtype=float),
                    f.radius,
                    f.packing or "hex",
                    polydispersity=f.polydispersity,
                    seed=f.seed,
                    angle_deg=f.angle,
                    origin=None if f.origin is None else np.asarray(f.origin, dtype=float),
                    clearance=f.clearance,
                )
        else:
            d = np.asarray(body.discs, dtype=float)
            x, y, r = d[:, 0], d[:, 1], d[:, 2]
        n = x.size
        xs.append(x)
        ys.append(y)
        rs.append(r)
        mats.append(np.full(n, mat_names.index(body.material), np.int32))
        bodies.append(np.full(n, b_idx, np.int32))
        roles.append(np.full(n, ROLE_CODES[body.role], np.int8))
        held.append(np.full(n, body.hold_during_turn_on))
        locked.append(np.full(n, body.rotation == "locked"))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    r = np.concatenate(rs)
    mat = np.concatenate(mats)
    rho = np.array([_density(scene.materials[n], g) for n in mat_names])
    mass = rho[mat] * math.pi * r**2 * scene.thickness
    # A locked disc has infinite rotational inertia (1/I = 0 stops its spin).
    inertia = np.where(np.concatenate(locked), np.inf, 0.5 * mass * r**2)
    corners = np.array(
        [orient_ccw(np.asarray(e.corners, dtype=float)) for e in scene.elements]
    ).reshape(-1, 4, 2)
    emat = np.array([mat_names.index(e.material) for e in scene.elements], np.int32)
    by_role: dict[str, list[int]] = {}
    for i, b in enumerate(scene.bodies):
        by_role.setdefault(b.role, []).append(i)
    return Model(
        x=x,
        y=y,
        r=r,
        mass=mass,
        inertia=inertia,
        mat=mat,
        body=np.concatenate(bodies),
        role=np.concatenate(roles),
        held=np.concatenate(held),
        corners=corners,
        emat=emat,
        element_names=[e.name for e in scene.elements],
        body_names=[b.name for b in scene.bodies],
        material_names=mat_names,
        tables=tables,
        gravity=g,
        thickness=scene.thickness,
        bodies_of_role=by_role,
        element_unit_weight=rho[emat] * g if emat.size else np.zeros(0),
        body_density=[float(rho[mat_names.index(b.material)]) for b in scene.bodies],
    )


def critical_time_step(model: Model) -> tuple[float, str]:
    """sqrt(m/k) of the lightest disc on the stiffest spring it can touch, reduced for the
    largest dashpot ratio zeta by (sqrt(1 + zeta^2) - zeta); and a description of that contact."""
    t = model.tables
    present = np.unique(np.concatenate([model.mat, model.emat]))
    best = math.inf
    what = ""
    for m_id in np.unique(model.mat):
        lightest = float(model.mass[model.mat == m_id].min())
        for other in present:
            k = max(t.kn[m_id, other], t.ks[m_id, other])
            if k <= 0:
                continue
            zeta = max(t.zn[m_id, other], t.zs[m_id, other])
            dt = math.sqrt(lightest / k) * (math.sqrt(1.0 + zeta * zeta) - zeta)
            if dt < best:
                best = dt
                what = (
                    f"{model.material_names[m_id]} disc of {lightest:.4g} kg on "
                    f"{model.material_names[other]} (k = {k:.4g} N/m, zeta = {zeta:g})"
                )
    return best, what
