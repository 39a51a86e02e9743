"""Solid discs (rock, slide, impactor) in SPH water: the disc model's part of a coupled run.

The scene's disc bodies go through the disc model as in a disc-water run: the same fills,
time step, gravity turn-on (dry: the water is SPH, which starts hydrostatic, so a submerged
body settles under its full weight, not its buoyant weight), element kinematics and events.
Then `tsunami2d.coupling.SphDiscCoupling` steps them with the SPH water (docs/sph.md).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tsunami2d.core.progress import Progress
from tsunami2d.coupling import SphDiscCoupling
from tsunami2d.dem.stepper import Stepper, warm_up
from tsunami2d.dem.system import Model
from tsunami2d.dem.watchdog import watchdog
from tsunami2d.planning.terms import Plan
from tsunami2d.results.writer import ResultWriter
from tsunami2d.run.events import Disturbance, build_events
from tsunami2d.run.stages import arm_kinematics, gravity_turn_on
from tsunami2d.scene.schema import Scene
from tsunami2d.setup.model import build_model
from tsunami2d.setup.phases import domain_box
from tsunami2d.setup.timestep import time_step
from tsunami2d.sph import SphModel


@dataclass
class Solids:
    """The disc model of a coupled run, turned on and ready for its dynamic phase."""

    scene: Scene  # the SI scene of the disc bodies only
    model: Model
    stepper: Stepper
    dt: float  # s
    dt_critical: float  # s
    domain: tuple[float, float, float, float]
    turn_on_steps: int
    turn_on_time: float  # s
    stopped: bool  # cancelled during the turn-on
    compile_time: float  # s, the disc kernels' (warm_up)
    #: events after t = 0: (time s, disc step index, disturbance), in time order
    events: list[tuple[float, int, Disturbance]] = field(default_factory=list)
    coupling: SphDiscCoupling | None = None

    def discs(self) -> np.ndarray:
        """(n, 3) x, y, r [m] of the discs in generation order, where they are now."""
        s = self.stepper
        return np.stack([s.by_gid(s.x), s.by_gid(s.y), s.by_gid(s.r)], axis=1)

    def couple(self, m: SphModel) -> SphDiscCoupling:
        """Couple the discs with the SPH water ``m`` (built around :meth:`discs`)."""
        self.coupling = SphDiscCoupling(m, self.stepper, np.arange(self.model.n_discs))
        return self.coupling

    def act(self, t: float) -> None:
        """Apply the events due by time t [s]."""
        while self.events and self.events[0][0] <= t + 1e-12:
            _, k, d = self.events.pop(0)
            d.apply(self.stepper, k, self.dt)

    def next_event(self) -> float:
        """Time [s] of the next event, inf if none."""
        return self.events[0][0] if self.events else math.inf

    def check(self, t: float) -> None:
        """The disc model's watchdog (NumericalInstability with a diagnosis)."""
        sc = self.scene
        remove = sc.domain is not None and sc.domain.on_exit == "remove"
        watchdog(self.stepper, self.domain, t, "dynamic", remove)


def disc_bodies(si: Scene) -> Scene:
    """The SI scene with only its disc bodies: the SPH water and the materials only it uses
    (which have no stiffness: the water's is its sound speed) left out."""
    bodies = [b for b in si.bodies if b.model == "discs"]
    used = {b.material for b in bodies} | {e.material for e in si.elements}
    materials = {k: v for k, v in si.materials.items() if k in used}
    return si.model_copy(update={"bodies": bodies, "materials": materials})


def prepare_solids(
    si: Scene,
    plan: Plan,
    progress: Callable[[Progress], None] | None,
    should_stop: Callable[[], bool] | None,
    wall0: float,
    warnings: list[str],
) -> Solids | None:
    """Build and turn on the scene's solid discs (None without any); events at t = 0 are
    applied, later ones are kept in :attr:`Solids.events`."""
    if not any(b.model == "discs" for b in si.bodies):
        return None
    ds = disc_bodies(si)
    model = build_model(ds, progress=progress, wall0=wall0)
    dt, dtc = time_step(ds, model)
    c0 = time.perf_counter()
    warm_up(plan)
    compile_time = time.perf_counter() - c0
    s = Stepper(model, plan, dt, skin=si.run.skin_factor * float(model.r.max()))
    domain = domain_box(ds, model)
    steps, t_on, stopped = gravity_turn_on(
        ds, s, plan, domain, progress, should_stop, wall0, warnings
    )
    arm_kinematics(ds, s)
    events = sorted(
        ((k * dt, k, d) for d in build_events(ds, model.body_names) for k in d.event_steps(dt)),
        key=lambda e: e[0],
    )
    s.come_to_rest()
    while events and events[0][1] == 0:
        events.pop(0)[2].apply(s, 0, dt)
    s.restart_at_rest()
    return Solids(ds, model, s, dt, dtc, domain, steps, t_on, stopped, compile_time, events)


def write_disc_statics(writer: ResultWriter, model: Model, body_names: list[str]) -> None:
    """The discs' radius, mass, body (an index of ``body_names``, the whole scene's bodies)
    and role, as a disc-water run writes them."""
    body = np.array([body_names.index(model.body_names[b]) for b in model.body], np.int32)
    writer.write_static(
        "particles/discs",
        {"radius": model.r, "mass": model.mass, "body": body,
         "role": model.role.astype(np.int32)},
        units={"radius": "m", "mass": "kg"},
        attrs={"role_names": ["water", "rock", "slide", "impactor"]},
    )  # fmt: skip
