"""What a scene asks of each phase (damping in the gravity turn-on and in the dynamic analysis) and
the box outside which a disc has left the model."""

from __future__ import annotations

import numpy as np

from tsunami2d.dem.stepper import Phase
from tsunami2d.dem.system import Model
from tsunami2d.planning.terms import Plan
from tsunami2d.scene.schema import Scene


def phase_of(scene: Scene, model: Model, plan: Plan, turn_on: bool) -> Phase:
    t = model.tables
    if turn_on:
        to = scene.run.turn_on
        return Phase(to.global_damping, to.local_damping, t.zn, t.zs, plan["local_damping"])
    return Phase(scene.damping.global_, 0.0, t.zn, t.zs, plan["local_damping"])


def domain_box(scene: Scene, model: Model) -> tuple[float, float, float, float]:
    if scene.domain is not None:
        d = scene.domain
        return d.xmin, d.xmax, d.ymin, d.ymax
    r = model.r[:, None]
    xy = np.stack([model.x, model.y], 1)
    pts = np.concatenate([xy - r, xy + r, model.corners.reshape(-1, 2)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    # Enlarged by the model's extent, and by at least 10 radii (a lone disc has no extent).
    span = max(float(max(hi - lo)), 10.0 * float(model.r.max()))
    return lo[0] - span, hi[0] + span, lo[1] - span, hi[1] + span
