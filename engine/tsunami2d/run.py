"""An analysis: plan -> setup -> gravity turn-on -> dynamic analysis -> recorders -> HDF5.

Contract: :func:`simulate` runs a scene in chunks of steps between events (samples, frames,
disturbance events), calling ``progress`` after each chunk and stopping cleanly when ``should_stop``
returns True. A watchdog checks every chunk for non-finite values, excessive overlap and zones
leaving the domain; on a violation the partial results are closed as "incomplete" with the
diagnosis and :class:`NumericalInstability` is raised. The result file is written under a
temporary name and renamed only when closed.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import __version__
from ._threads import ThreadGovernor
from .disturbances import Disturbance, build_events, build_kinematics
from .errors import NumericalInstability, TurnOnFailed
from .integrate import finite_check
from .model import Model, build_model, critical_time_step
from .physics_plan import Plan, make_plan
from .recorders import build_recorders
from .results import ResultWriter
from .scene import parse_scene, to_si
from .scene.schema import Scene
from .stepper import Phase, Stepper, warm_up

#: The watchdog stops a run when an overlap exceeds this fraction of the smaller radius.
MAX_OVERLAP = 0.5
#: With the energy budget recorded, the run stops when the books gain this fraction of the
#: initial potential energy (the seed case stays within 0.2 %).
MAX_ENERGY_GROWTH = 0.05
#: Simulated time between removals of discs that left the domain (domain.on_exit = "remove"), s.
REMOVAL_INTERVAL = 0.05
#: Steps per turn-on chunk (energy ratio and overlap are checked between chunks).
TURN_ON_CHUNK = 50


@dataclass
class Progress:
    """What a progress callback receives."""

    phase: str  # "fill" (a fluid fill settling), "turn-on" or "dynamic"
    time: float  # simulated time of the phase, s
    end_time: float  # s
    steps: int
    wall: float  # s since the start of simulate
    fraction: float  # 0..1 of the whole analysis (turn-on counted as its first 10 %)


@dataclass
class RunSummary:
    """Figures of a finished run (SI)."""

    status: str
    path: str | None
    n_discs: int
    n_elements: int
    dt: float
    dt_critical: float
    steps: int
    turn_on_steps: int
    turn_on_time: float
    wall_time: float
    compile_time: float
    particle_steps_per_second: float
    rebuilds: int
    removed_discs: int
    threads: str = ""  # threads and threading layer the kernels ran on, and why
    recorders: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _phase(scene: Scene, model: Model, plan: Plan, turn_on: bool) -> Phase:
    t = model.tables
    if turn_on:
        to = scene.run.turn_on
        return Phase(to.global_damping, to.local_damping, t.zn, t.zs, plan["local_damping"])
    return Phase(scene.damping.global_, 0.0, t.zn, t.zs, plan["local_damping"])


def _domain(scene: Scene, model: Model) -> tuple[float, float, float, float]:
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


def _watchdog(
    s: Stepper,
    domain: tuple[float, float, float, float],
    t: float,
    phase: str,
    remove: bool = False,
    limit: float = MAX_OVERLAP,
    skip_domain: bool = False,
) -> None:
    """Stop the run with a diagnosis on non-finite values, overlaps above ``limit`` (fraction
    of the radius), tunnelling into elements, or discs leaving the domain (with ``remove``:
    take those out of the analysis instead; with ``skip_domain`` the domain is not looked at)."""
    bad = finite_check(s.x, s.y, s.vx, s.vy)
    base = {"phase": phase, "time": t, "step": s.step, "time_step": s.dt}
    if bad >= 0:
        raise NumericalInstability(
            f"non-finite position or velocity of disc {int(s.gid[bad])} at t = {t:.4g} s",
            {
                **base,
                "quantity": "non-finite state",
                "zones": [int(s.gid[bad])],
                "fix": "reduce run.safety_factor or the time step",
            },
        )
    ratio, gi, gj = s.max_overlap()
    if ratio > limit:
        raise NumericalInstability(
            f"overlap of discs {gi} and {gj} reached {ratio:.3g} of the smaller radius at "
            f"t = {t:.4g} s (limit {limit:.3g}); time step {s.dt:.4g} s",
            {
                **base,
                "quantity": "overlap / radius",
                "value": ratio,
                "limit": limit,
                "zones": [gi, gj],
                "fix": "reduce the time step (run.safety_factor) or stiffen the materials",
            },
        )
    ratio, gi, e = s.max_element_overlap()
    if ratio > limit:
        name = s.model.element_names[e]
        raise NumericalInstability(
            f"disc {gi} overlaps element {name!r} by {ratio:.3g} of its radius at t = {t:.4g} s "
            f"(limit {limit:.3g}{'; its centre is inside: tunnelling' if ratio > 1 else ''}); "
            f"time step {s.dt:.4g} s",
            {
                **base,
                "quantity": "disc-element overlap / radius",
                "value": ratio,
                "limit": limit,
                "zones": [gi],
                "elements": [name],
                "fix": "reduce the time step (run.safety_factor), stiffen the element's "
                "material, or make the element thicker",
            },
        )
    if skip_domain:
        return
    out = (s.x < domain[0]) | (s.x > domain[1]) | (s.y < domain[2]) | (s.y > domain[3])
    out &= s.role >= 0
    if out.any() and remove:
        s.remove(out)
    elif out.any():
        ids = s.gid[out][:10].tolist()
        raise NumericalInstability(
            f"{int(out.sum())} discs left the domain at t = {t:.4g} s (e.g. {ids})",
            {
                **base,
                "quantity": "zones outside the domain",
                "value": int(out.sum()),
                "zones": ids,
                "fix": "check that the model is closed (elements under and beside "
                "the water), enlarge the domain, or reduce the time step",
            },
        )


def time_step(si: Scene, model: Model) -> tuple[float, float]:
    """The time step of an SI scene and the critical one, s. ``auto``: the safety factor times
    the critical step, shortened by the kinematic limit and so that the sample interval is a
    whole number of steps (samples then fall exactly on its multiples). A step the user fixes
    is taken as given, unless it is beyond a stable limit (:func:`check_fixed_time_step`)."""
    dtc, what = critical_time_step(model)
    rc = si.run
    v = prescribed_speed(si, model)
    if rc.time_step != "auto":
        dt = float(rc.time_step)
        check_fixed_time_step(dt, dtc, what, v, float(model.r.min()), rc.safety_factor)
        return dt, dtc
    # Kinematic limit: nothing the scene sets moving may travel more than KINEMATIC_FRACTION
    # of the smallest radius in one step (a fast impactor would otherwise tunnel).
    dt = rc.safety_factor * dtc
    if v > 0:
        dt = min(dt, KINEMATIC_FRACTION * float(model.r.min()) / v)
    interval = si.outputs.sample_interval
    return interval / math.ceil(interval / dt), dtc


#: Largest travel per step, as a fraction of the smallest radius, of what a scene sets moving.
KINEMATIC_FRACTION = 0.05
#: A user-fixed step is refused when what the scene sets moving travels more than this
#: fraction of the smallest radius in one step: in a single step it can then press into
#: whatever it meets by the overlap at which the watchdog stops a run (MAX_OVERLAP).
KINEMATIC_REFUSAL = MAX_OVERLAP


def check_fixed_time_step(dt: float, dtc: float, what: str, speed: float, r_min: float,
                          safety_factor: float) -> None:  # fmt: skip
    """Refuse a user-fixed time step ``dt`` (s) beyond a stable limit, as a
    ``pydantic.ValidationError`` at ``run.time_step`` that states the limit and the fix:

    - above the critical step ``dtc`` = sqrt(m/k) (s, with the dashpot correction) of the
      stiffest contact of the lightest disc (``what`` describes it): a one-dimensional chain of
      such contacts has its highest mode at omega = 2 sqrt(k/m), which leapfrog integrates
      only while omega dt < 2;
    - or so long that a prescribed ``speed`` (m/s) covers more than KINEMATIC_REFUSAL of the
      smallest radius ``r_min`` (m) in one step.

    A step below both limits may still be unstable (a packed lattice has modes above
    2 sqrt(k/m), up to sqrt(6 k/m) for equal frictionless discs in a hexagonal one); the
    watchdog catches those runs. See docs/stability.md."""
    from pydantic import ValidationError
    from pydantic_core import InitErrorDetails, PydanticCustomError

    problems: list[str] = []
    # A relative tolerance of 1e-9: a step given as exactly the critical one is accepted.
    if dt > dtc * (1.0 + 1e-9):
        problems.append(
            f"time step {dt:.4g} s is above the critical time step {dtc:.4g} s = sqrt(m/k) of "
            f"the stiffest contact ({what}), the stable limit of explicit integration; use "
            f'"auto" (run.safety_factor = {safety_factor:g} of the critical step) or a step of '
            f"at most {safety_factor * dtc:.4g} s"
        )
    if speed > 0 and speed * dt > KINEMATIC_REFUSAL * r_min * (1.0 + 1e-9):
        limit = KINEMATIC_REFUSAL * r_min / speed
        problems.append(
            f"time step {dt:.4g} s lets the fastest prescribed motion ({speed:.4g} m/s) travel "
            f"{speed * dt / r_min:.3g} of the smallest radius ({r_min:.4g} m) in one step, "
            f"above the limit {KINEMATIC_REFUSAL:g}: it would tunnel or explode on contact; "
            f'use "auto" (travel {KINEMATIC_FRACTION:g} of the radius per step) or a step of '
            f"at most {KINEMATIC_FRACTION * r_min / speed:.4g} s (refused above {limit:.4g} s)"
        )
    if problems:
        # Braces would be read as placeholders of the message template.
        items = [
            InitErrorDetails(
                type=PydanticCustomError(
                    "unstable_time_step", p.replace("{", "(").replace("}", ")")
                ),
                loc=("run", "time_step"),
                input=dt,
            )
            for p in problems
        ]
        raise ValidationError.from_exception_data("Scene", items)


def prescribed_speed(si: Scene, model: Model) -> float:
    """The largest speed (m/s) a scene prescribes: impacts, bursts, element motion (with the
    rotation's speed at the elements' far corners) and base shaking (from its velocity)."""
    from .disturbances import build_kinematics, history

    speeds = [0.0]
    for d in si.disturbances:
        if d.kind == "impact":
            speeds.append(math.hypot(*d.velocity) + abs(d.spin) * float(model.r.max()) * 10)
        elif d.kind == "burst":
            speeds.append(d.velocity)
    centres = model.corners.mean(axis=1) if model.n_elements else np.zeros((0, 2))
    kin = build_kinematics(si, model.element_names, [e.role for e in si.elements], centres)
    if kin is not None:
        tab = kin.table
        if kin.elements.size:
            reach = float(np.ptp(model.corners.reshape(-1, 2), axis=0).max())
            speeds.append(float(np.max(np.hypot(tab[:, 4], tab[:, 5]) + np.abs(tab[:, 6]) * reach)))
        if kin.base is not None:
            _t, _dx, _dy, vx, vy = history(kin.base, "acceleration")
            speeds.append(float(np.max(np.hypot(vx, vy))))
    return max(speeds)


def simulate(
    scene: Scene | dict[str, Any] | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    progress: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    threads: int | None = None,
) -> RunSummary:
    """Run an analysis (turn-on, then the dynamic analysis) and write results to ``out``.

    ``scene`` may be a Scene, a dict, a JSON string or a path. Returns a :class:`RunSummary`
    in SI units; raises :class:`NumericalInstability` (after closing partial results) if the
    run goes wrong. ``should_stop`` is polled between chunks: a True answer ends the run with
    status "cancelled". ``threads``: how many threads the kernels use (default: chosen from
    the model's size and the idle cores, :mod:`tsunami2d._threads`; results do not depend on it).
    """
    wall0 = time.perf_counter()
    if isinstance(scene, os.PathLike) or (isinstance(scene, str) and scene.endswith(".json")):
        from .scene import load_scene

        scene = load_scene(scene)
    user_scene = parse_scene(scene)  # type: ignore[arg-type]
    si = to_si(user_scene)
    plan = make_plan(si)
    model = build_model(si, progress=progress, wall0=wall0)
    dt, dtc = time_step(si, model)
    governor = ThreadGovernor(model.n_discs, threads)
    try:
        return _analyse(si, user_scene, plan, model, dt, dtc, governor, out, progress,
                        should_stop, wall0)  # fmt: skip
    finally:
        governor.close()


def _analyse(
    si: Scene,
    user_scene: Scene,
    plan: Plan,
    model: Model,
    dt: float,
    dtc: float,
    governor: ThreadGovernor,
    out: str | os.PathLike[str] | None,
    progress: Callable[[Progress], None] | None,
    should_stop: Callable[[], bool] | None,
    wall0: float,
) -> RunSummary:
    rc = si.run
    # Compiling (or loading from the disk cache) every kernel on a two-disc model keeps the JIT
    # cost out of the step rate, and shows it; first, as the stepper's setup below builds its
    # neighbour lists with compiled kernels too.
    c0 = time.perf_counter()
    warm_up(plan)
    t_compile = time.perf_counter() - c0
    s = Stepper(model, plan, dt, skin=rc.skin_factor * float(model.r.max()))
    s.governor = governor
    domain = _domain(si, model)
    writer = None
    if out is not None:
        writer = ResultWriter(
            out,
            scene_json=user_scene.model_dump_json(by_alias=True),
            units=user_scene.units,
            engine_version=__version__,
            plan=plan.as_dict(),
            metadata={"dt": dt, "dt_critical": dtc, "n_discs": model.n_discs},
        )
        writer.write_static(
            "particles/discs",
            {
                "radius": model.r,
                "mass": model.mass,
                "body": model.body.astype(np.int32),
                "role": model.role.astype(np.int32),
            },
            units={"radius": "m", "mass": "kg"},
            attrs={"role_names": ["water", "rock", "slide", "impactor"]},
        )
        writer.write_strings("parameters", "body_names", model.body_names)
        writer.write_strings("particles/elements", "names", model.element_names)
    warnings: list[str] = []
    status = "complete"
    try:
        s.phase = _phase(si, model, plan, turn_on=True)
        turn_on_steps, turn_on_time, stopped = 0, 0.0, False
        if not rc.turn_on.skip:
            turn_on_steps, turn_on_time, stopped = _turn_on(
                si, s, domain, progress, should_stop, wall0, warnings
            )
        else:
            s.advance(1, stop_before_drift=True)
            turn_on_steps = 1
        s.phase = _phase(si, model, plan, turn_on=False)
        recs: dict[str, Any] = {}
        if stopped:
            status = "cancelled"  # during turn-on: nothing of the dynamic analysis to record
        else:
            recs, frames = build_recorders(si, s, writer)
            status = _dynamic(si, s, recs, frames, domain, progress, should_stop, wall0)
    except NumericalInstability as exc:
        if writer is not None:
            writer.write_summary({"status": "incomplete", "diagnosis": exc.report})
            writer.close(status="incomplete", diagnosis=json.dumps(exc.report, default=str))
        raise
    except BaseException as exc:
        if writer is not None:
            writer.close(status="incomplete", diagnosis=repr(exc))
        raise
    wall = time.perf_counter() - wall0
    total_steps = s.step
    summary = RunSummary(
        status=status,
        path=str(out) if out is not None else None,
        n_discs=model.n_discs,
        n_elements=model.n_elements,
        dt=dt,
        dt_critical=dtc,
        steps=total_steps - turn_on_steps,
        turn_on_steps=turn_on_steps,
        turn_on_time=turn_on_time,
        wall_time=wall,
        compile_time=t_compile,
        particle_steps_per_second=model.n_discs * total_steps / max(wall - t_compile, 1e-9),
        rebuilds=s.rebuilds,
        removed_discs=s.removed,
        threads=governor.describe(),
        recorders={k: r.summary() for k, r in recs.items()},
        warnings=warnings,
    )
    if writer is not None:
        writer.write_summary({k: v for k, v in summary.as_dict().items() if k != "path"})
        writer.close(status=status)
    return summary


def _turn_on(
    si: Scene,
    s: Stepper,
    domain: tuple[float, float, float, float],
    progress: Callable[[Progress], None] | None,
    should_stop: Callable[[], bool] | None,
    wall0: float,
    warnings: list[str],
    phase: str = "turn-on",
    share: float = 0.1,
    min_steps: int = 0,
) -> tuple[int, float, bool]:
    """Gravity turn-on; returns (steps, simulated time, stopped by should_stop). Progress is
    reported as ``phase``, as the first ``share`` of the whole analysis. It does not finish
    before ``min_steps`` (a loose fill starts at rest: its KE/PE is small before it falls)."""
    to = si.run.turn_on
    free = s.free.astype(bool)
    if not free.any():
        s.advance(1, stop_before_drift=True)
        return 1, s.dt, False
    y0 = float((s.y - s.r).min())
    n_max = max(1, int(math.ceil(to.max_time / s.dt)))
    # A scene generated or given with overlaps is relaxed here: the watchdog only stops a
    # turn-on whose overlaps grow beyond those it started with.
    limit = max(MAX_OVERLAP, 1.1 * s.max_overlap()[0], 1.1 * s.max_element_overlap()[0])
    steps = 0
    ratio = math.inf
    ratio0 = math.nan
    overlap = 0.0
    fraction = 0.0
    while steps < n_max:
        k = min(TURN_ON_CHUNK, n_max - steps)
        s.advance(k, stop_before_drift=True)
        steps += k
        t = steps * s.dt
        _watchdog(s, domain, t, "turn-on", limit=limit)
        free = s.free.astype(bool)
        ke = s.kinetic_energy()
        pe = float(np.sum((s.y[free] - y0) / s.inv_m[free]) * s.model.gravity)
        ratio = abs(ke) / max(pe, 1e-300)
        overlap = s.max_overlap()[0]
        if progress is not None:
            # Progress moves with time and with the energy ratio's fall (on a log scale) from
            # its first value to the target, whichever is further; it never goes back.
            if not math.isfinite(ratio0) and ratio > 0:
                ratio0 = ratio
            settled = 0.0
            if math.isfinite(ratio0) and ratio0 > to.energy_ratio and ratio > 0:
                settled = math.log(ratio0 / ratio) / math.log(ratio0 / to.energy_ratio)
            fraction = max(fraction, min(1.0, max(t / to.max_time, settled)))
            progress(
                Progress(phase, t, to.max_time, steps, time.perf_counter() - wall0,
                         share * fraction)
            )  # fmt: skip
        if should_stop is not None and should_stop():
            return steps, t, True
        settled = ratio < to.energy_ratio and overlap <= to.max_overlap
        if settled and steps >= max(2 * TURN_ON_CHUNK, min_steps):
            return steps, t, False
    if overlap > to.max_overlap:
        raise TurnOnFailed(
            f"turn-on did not settle in {to.max_time} s: overlaps still reach {overlap:.3g} of "
            f"the smaller radius (limit run.turn_on.max_overlap = {to.max_overlap})",
            {
                "phase": "turn-on",
                "quantity": "overlap / radius",
                "value": overlap,
                "limit": to.max_overlap,
                "time": steps * s.dt,
                "time_step": s.dt,
                "fix": "stiffen the materials, or raise run.turn_on.max_time",
            },
        )
    warnings.append(
        f"turn-on reached max_time {to.max_time} s with KE/PE = {ratio:.3g} "
        f"(target {to.energy_ratio:g}); the model may not be fully at rest"
    )
    return steps, steps * s.dt, False


def _dynamic(
    si: Scene,
    s: Stepper,
    recs: dict[str, Any],
    frames: Any,
    domain: tuple[float, float, float, float],
    progress: Callable[[Progress], None] | None,
    should_stop: Callable[[], bool] | None,
    wall0: float,
) -> str:
    dt = s.dt
    n_total = int(math.ceil(si.run.duration / dt - 1e-9))
    k_sample = max(1, int(round(si.outputs.sample_interval / dt)))
    k_frame = (
        max(1, int(round(si.outputs.frames.interval / dt))) if si.outputs.frames is not None else 0
    )
    kin = build_kinematics(si, s.model.element_names, [e.role for e in si.elements], s.ecen)
    if kin is not None:
        if kin.elements.size:
            s.set_motion(kin.elements, kin.start, kin.table, kin.pivot)
        if kin.base is not None:
            s.set_base_shaking(kin.base)
        s.kinematics_on = True
    events: dict[int, list[Disturbance]] = {}
    for d in build_events(si, s.model.body_names):
        for k in d.event_steps(dt):
            events.setdefault(k, []).append(d)

    def act(n: int) -> None:
        for d in events.pop(n, []):
            d.apply(s, n, dt)

    s.come_to_rest()
    act(0)
    s.restart_at_rest()
    remove = si.domain is not None and si.domain.on_exit == "remove"
    # Discs that left the domain are taken out every REMOVAL_INTERVAL, whatever the outputs:
    # a removed disc is frozen where it is, so when that happens is physics, and the sample
    # or frame interval must not decide it.
    k_remove = max(1, int(round(REMOVAL_INTERVAL / dt))) if remove else 0
    step0 = s.step - 1  # the first kick of t = 0 is done, its drift pending

    def record(n: int) -> None:
        t = n * dt
        if n % k_sample == 0 or n == n_total:
            for r in recs.values():
                r.sample(s, t, n)
        if k_frame and n % k_frame == 0 and frames is not None:
            frames.sample(s, t, n)

    record(0)
    n = 0
    last_report = 0.0
    while n < n_total:
        nxt = min(n_total, (n // k_sample + 1) * k_sample)
        if k_frame:
            nxt = min(nxt, (n // k_frame + 1) * k_frame)
        if k_remove:
            nxt = min(nxt, (n // k_remove + 1) * k_remove)
        for k in events:
            if n < k < nxt:
                nxt = k
        s.advance(nxt - n, stop_before_drift=True)
        n = nxt
        assert s.step - 1 - step0 == n
        t = n * dt
        _watchdog(s, domain, t, "dynamic", remove, skip_domain=remove and n % k_remove != 0)
        act(n)
        record(n)
        energy = recs.get("energy")
        if energy is not None and energy.growth() > MAX_ENERGY_GROWTH:
            raise NumericalInstability(
                f"the energy books grew by {100 * energy.growth():.3g} % (of the initial "
                f"potential energy or the work put in) by t = {t:.4g} s (limit "
                f"{100 * MAX_ENERGY_GROWTH:g} %): the integration is creating energy; "
                f"time step {dt:.4g} s",
                {"phase": "dynamic", "time": t, "step": n, "time_step": dt,
                 "quantity": "energy growth / initial potential energy",
                 "value": energy.growth(), "limit": MAX_ENERGY_GROWTH, "zones": [],
                 "fix": "reduce the time step (run.safety_factor)"},
            )  # fmt: skip
        now = time.perf_counter()
        if progress is not None and (now - last_report > 0.1 or n >= n_total):
            last_report = now
            progress(
                Progress("dynamic", t, si.run.duration, n, now - wall0, 0.1 + 0.9 * n / n_total)
            )
        if should_stop is not None and should_stop():
            return "cancelled"
    return "complete"
