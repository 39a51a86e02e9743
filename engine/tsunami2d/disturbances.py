"""Disturbances: what sets the calm, settled model in motion during the dynamic analysis.

Contract: each scene disturbance becomes an object with two hooks the run loop calls —
``event_steps(dt)``, the step indices at which it must act (the loop ends a chunk there), and
``apply(stepper, step, dt)``, called at the instant of each of those steps, once its forces
are evaluated: it takes effect from the next kick (a disturbance at t = 0 from the first).
A disturbance acts only on what it names, and one the scene does not list is not built, so
it costs nothing. This release: the release of held bodies (rockfall, subaerial or submarine
landslide); tilts, fault offsets, motion histories, impacts and bursts plug in here.
"""

from __future__ import annotations

from typing import Protocol

from .scene.schema import Release, Scene
from .stepper import Stepper


class Disturbance(Protocol):
    def event_steps(self, dt: float) -> list[int]: ...

    def apply(self, s: Stepper, step: int, dt: float) -> None: ...


class ReleaseBodies:
    """Held bodies become free at a time (s); from then on gravity and contacts move them."""

    def __init__(self, spec: Release, body_names: list[str]) -> None:
        self.time = spec.time
        self.bodies = [body_names.index(b) for b in spec.bodies]

    def event_steps(self, dt: float) -> list[int]:
        return [int(round(self.time / dt))]

    def apply(self, s: Stepper, step: int, dt: float) -> None:
        s.release(self.bodies)


def build_disturbances(scene: Scene, body_names: list[str]) -> list[Disturbance]:
    """The disturbances of an SI scene, in the order given."""
    out: list[Disturbance] = []
    for d in scene.disturbances:
        if d.kind == "release":
            out.append(ReleaseBodies(d, body_names))
    return out
