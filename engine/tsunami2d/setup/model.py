"""Setup: an SI scene becomes flat arrays (structure of arrays) of zones and material tables.

Contract: :func:`build_model` is pure numpy, run once per analysis. Disc mass m = rho pi r^2 t and
inertia I = m r^2 / 2 (a solid disc of thickness t); elements are kinematic convex quads stored
counter-clockwise. Pair tables are (nm, nm) over one material index space shared by discs and
elements; a pair's springs are the two coatings in series, its friction and cohesion the weaker
of the two unless a pair override says otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tsunami2d.dem.system import Model
from tsunami2d.scene.packing import fill_polygon
from tsunami2d.scene.schema import Scene
from tsunami2d.setup.assemble import assemble
from tsunami2d.setup.materials import density, scene_gravity

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]


def build_model(
    scene: Scene,
    *,
    settle_fills: bool = True,
    progress: Callable[[Any], None] | None = None,
    wall0: float | None = None,
) -> Model:
    """Zones and tables of an SI scene (``scene.units == "SI"``). ``settle_fills=False``
    leaves 'fluid' fills loose and topped up, unsettled (cheap; for cost estimates).
    ``progress`` receives :class:`tsunami2d.core.progress.Progress` with phase "fill" while a fluid
    fill settles (``wall0``: the perf_counter origin of its wall times)."""
    if scene.units != "SI":
        raise ValueError("build_model needs an SI scene; convert it with tsunami2d.scene.to_si")
    g = scene_gravity(scene)
    discs: list[tuple[F64, F64, F64]] = []
    for b_idx, body in enumerate(scene.bodies):
        if body.fill is not None:
            f = body.fill
            if f.radius is None:
                raise ValueError(f"bodies.{b_idx}.fill.radius is unset: build from to_si(scene)")
            if f.packing == "fluid":
                from tsunami2d.setup.fill import fluid_fill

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
                from tsunami2d.setup.fill import random_fill

                body_mat = scene.materials[body.material]
                x, y, r = random_fill(
                    np.asarray(f.polygon, dtype=float),
                    f.radius,
                    polydispersity=f.polydispersity,
                    seed=f.seed,
                    clearance=f.clearance,
                    density=density(body_mat, g),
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
        discs.append((x, y, r))
    return assemble(scene, discs)
