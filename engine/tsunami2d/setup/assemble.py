"""The disc system of an SI scene whose bodies' discs are known: masses and inertias, elements
stored counter-clockwise, material indices and the pair tables (:class:`Model`). Disc mass
m = rho pi r^2 t and inertia I = m r^2 / 2 (a solid disc of thickness t)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from tsunami2d.core.geometry import orient_ccw
from tsunami2d.dem.system import Model
from tsunami2d.scene.schema import ROLE_CODES, Scene
from tsunami2d.setup.materials import density, pair_tables, scene_gravity

F64 = NDArray[np.float64]


def assemble(scene: Scene, discs: list[tuple[F64, F64, F64]] | None = None) -> Model:
    """The model of an SI scene, with ``discs[b]`` = (x, y, r) (m) of body ``b``; without
    ``discs`` every body must list its discs explicitly (``bodies[b].discs``)."""
    if discs is None:
        discs = []
        for b_idx, body in enumerate(scene.bodies):
            if body.discs is None:
                raise ValueError(f"bodies.{b_idx} has a fill: build it with build_model")
            d = np.asarray(body.discs, dtype=float)
            discs.append((d[:, 0], d[:, 1], d[:, 2]))
    g = scene_gravity(scene)
    mat_names, tables = pair_tables(scene)
    xs, ys, rs, mats, bodies, roles, held, locked = [], [], [], [], [], [], [], []
    for b_idx, (body, (x, y, r)) in enumerate(zip(scene.bodies, discs, strict=True)):
        n = x.size
        xs.append(x)
        ys.append(y)
        rs.append(r)
        mats.append(np.full(n, mat_names.index(body.material), np.int32))
        bodies.append(np.full(n, b_idx, np.int32))
        roles.append(np.full(n, ROLE_CODES[body.role], np.int8))
        held.append(np.full(n, body.hold_during_turn_on or body.fixed))
        locked.append(np.full(n, body.rotation == "locked"))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    r = np.concatenate(rs)
    mat = np.concatenate(mats)
    rho = np.array([density(scene.materials[n], g) for n in mat_names])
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
