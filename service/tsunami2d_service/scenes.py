"""Admission of a scene: validate, canonicalise, estimate its cost, check it against the limits.

Everything here happens before a job is queued, so an over-limit scene costs nothing but this
check. A cheap count from the fills' areas first turns away absurd scenes before any packing is
built; then the engine's own estimate (:func:`tsunami2d.estimate`: the model built from the SI
scene, the time step, the steps with the turn-on at its ``max_time``, and the wall time from its
throughput model) gives the disc (or SPH particle) count, the steps and the run time, and
:mod:`.cost` the size of the result. Each limit exceeded is a 422 naming the field to change.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from operator import itemgetter
from typing import Any

import numpy as np
from pydantic import ValidationError

from .cost import result_size, result_size_detail, seconds_text
from .problems import (
    INVALID_SCENE,
    SCENE_OVER_LIMIT,
    Problem,
    errors_detail,
    validation_errors,
    where,
)
from .settings import Settings

SCENE_LOC = ("inputs", "scene")


@dataclass(frozen=True)
class Admitted:
    """A scene that passed every check: its canonical JSON, hash and cost estimate."""

    canonical: str
    scene_hash: str
    engine_version: str
    estimate: dict[str, Any]


def canonical_json(scene: Any) -> str:
    """The scene as canonical JSON: every field (defaults included) by alias, keys sorted, no
    whitespace. Two scenes that mean the same thing have the same canonical JSON."""
    data = scene.model_dump(mode="json", by_alias=True)
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def scene_hash(canonical: str, engine_version: str) -> str:
    return hashlib.sha256(f"tsunami2d {engine_version}\n{canonical}".encode()).hexdigest()


def invalid_scene(exc: ValidationError) -> Problem:
    errors = validation_errors(list(exc.errors()), SCENE_LOC)
    return Problem(422, "Invalid scene", errors_detail(errors), type=INVALID_SCENE, errors=errors)


def over_limit(what: str, value: float | None, limit: float, detail: str) -> Problem:
    return Problem(
        422,
        "Scene over the limits of this service",
        detail,
        type=SCENE_OVER_LIMIT,
        limit={"name": what, "value": value, "maximum": limit},
    )


def _too_fine(settings: Settings, loc: list[Any], detail: str, msg: str) -> Problem:
    return Problem(
        422,
        "Scene over the limits of this service",
        f"{where(loc)} {detail}; this service takes at most {settings.max_discs:,} discs or SPH "
        f"particles (TSUNAMI2D_MAX_DISCS); {msg}",
        type=SCENE_OVER_LIMIT,
        limit={"name": "max_discs", "value": None, "maximum": settings.max_discs},
        errors=[{"loc": loc, "msg": msg, "type": "value_error"}],
    )


def _rough_disc_count(si: Any, settings: Settings) -> int:
    """Discs and SPH particles of an SI scene from its fills' areas (no packing made)."""
    from tsunami2d.core.geometry import polygon_area
    from tsunami2d.scene.packing import count_estimate

    n = 0
    for k, body in enumerate(si.bodies):
        if body.model == "sph" and body.fill is not None and body.sph is not None:
            spacing = body.sph.spacing
            try:
                count = abs(polygon_area(body.fill.polygon)) / (spacing * spacing)
            except (ZeroDivisionError, OverflowError):
                count = math.inf
            if not math.isfinite(count) or count > 1.5 * settings.max_discs + 1000:
                loc = [*SCENE_LOC, "bodies", k, "sph", "spacing"]
                raise _too_fine(
                    settings,
                    loc,
                    f"({spacing:.3g} m in SI) gives about {_count(count)} SPH particles",
                    "use a larger spacing",
                )
            n += int(count)
        elif body.fill is not None and body.fill.radius is not None:
            try:
                n += count_estimate(body.fill.polygon, body.fill.radius, body.fill.packing)
            except (ZeroDivisionError, OverflowError):
                # The radius is so small that area / radius**2 leaves the range of a double
                # (radius**2 underflows to 0, or the count to inf): far too many discs.
                loc = [*SCENE_LOC, "bodies", k, "fill", "radius"]
                raise _too_fine(
                    settings,
                    loc,
                    f"({body.fill.radius:.3g} m in SI) is too small for its polygon: the fill "
                    "would have more discs than a double can count",
                    "use a larger radius",
                ) from None
        elif body.discs is not None:
            n += len(body.discs)
    return n


def _count(n: float) -> str:
    if not math.isfinite(n):
        return "infinitely many"
    return f"{int(n):,}" if n < 10**9 else f"{n:.2e}"  # no 200-digit numbers in a detail


def _no_finite_step(detail: str, loc: list[Any]) -> Problem:
    return Problem(
        422,
        "Invalid scene",
        detail,
        type=INVALID_SCENE,
        errors=[{"loc": loc, "msg": "no finite time step", "type": "value_error"}],
    )


def _steps_overflow(settings: Settings, dt: str) -> Problem:
    return over_limit(
        "max_steps",
        None,
        settings.max_steps,
        f"the time step{dt} is so short that the number of steps overflows a double; this "
        f"service runs at most {settings.max_steps:,} (TSUNAMI2D_MAX_STEPS); raise "
        "run.safety_factor (or run.time_step)",
    )


def _check_masses(si: Any) -> None:
    """422 naming the material whose discs' mass overflows (density x area beyond a double):
    nothing downstream (time step, estimate, the stored job) can hold an infinite mass. The
    largest disc of each body decides (the fill radius is the largest of a fill's discs)."""
    from tsunami2d.setup.materials import density, scene_gravity

    g = scene_gravity(si)
    for body in si.bodies:
        if body.model == "sph":
            continue
        if body.fill is not None and body.fill.radius is not None:
            r = body.fill.radius
        elif body.discs:
            r = max(body.discs, key=itemgetter(2))[2]  # at C speed: every sweep point pays it
        else:
            continue
        with np.errstate(over="ignore"):  # in doubles: Python's float ** raises instead
            rr = np.float64(r)
            mass = np.float64(density(si.materials[body.material], g)) * math.pi * rr * rr
            mass = mass * si.thickness
        if not np.isfinite(mass):
            loc = [*SCENE_LOC, "materials", body.material]
            raise _no_finite_step(
                f"{where(loc)}: its density gives discs of infinite mass (density x disc area "
                "overflows a double); give a realistic density or unit_weight",
                loc,
            )


def _non_finite(settings: Settings, overflow: bool) -> Problem:
    """The 422 of a scene whose time step (``overflow``: or its step count) left the range
    of a double."""
    if overflow:
        return _steps_overflow(settings, "")
    return _no_finite_step(
        "no finite time step follows from the scene's materials (their masses and "
        "stiffnesses are out of range)",
        [*SCENE_LOC, "run", "time_step"],
    )


def _what(est: Any) -> str:
    if est.n_sph_particles:
        return f"{est.n_sph_particles:,} SPH particles"
    return f"{est.n_discs:,} discs"


def _finer(si: Any) -> str:
    """The resolution fields of the scene, as a fix."""
    if any(b.model == "sph" for b in si.bodies):
        k = next(i for i, b in enumerate(si.bodies) if b.model == "sph")
        return f"a larger bodies[{k}].sph.spacing"
    return "a coarser fill radius"


def estimate(si: Any, settings: Settings) -> dict[str, Any]:
    """Disc (or SPH particle) count, time step, steps, result size (bytes) and run time (s)
    of an SI scene; raises :class:`Problem` (422) as soon as one exceeds the limits."""
    import tsunami2d
    from tsunami2d.core.errors import SceneTooLarge

    rough = _rough_disc_count(si, settings)
    if rough > 1.5 * settings.max_discs + 1000:
        raise over_limit(
            "max_discs",
            rough,
            settings.max_discs,
            f"the scene would have about {_count(rough)} discs; this service takes at most "
            f"{settings.max_discs:,} (TSUNAMI2D_MAX_DISCS)",
        )
    _check_masses(si)
    try:
        est = tsunami2d.estimate(si)  # a 'fluid' fill settles in the worker, not here
    except SceneTooLarge as exc:  # even the estimate would not fit in this host's memory
        raise over_limit("max_discs", rough, settings.max_discs, str(exc)) from None
    except (OverflowError, ZeroDivisionError):  # a step so short its count leaves a double
        raise _non_finite(settings, overflow=True) from None
    n = est.n_discs + est.n_sph_particles
    if n > settings.max_discs:
        raise over_limit(
            "max_discs",
            n,
            settings.max_discs,
            f"the scene has {_what(est)}; this service takes at most {settings.max_discs:,} "
            "(TSUNAMI2D_MAX_DISCS)",
        )
    dt, dtc = est.dt, est.dt_critical
    if not (dt > 0 and math.isfinite(dt) and dtc > 0 and math.isfinite(dtc)):
        raise _non_finite(settings, overflow=False)
    rc = si.run
    dynamic, turn_on = est.dynamic_steps, est.max_turn_on_steps
    steps = dynamic + turn_on
    if steps > settings.max_steps:
        raise over_limit(
            "max_steps",
            steps,
            settings.max_steps,
            f"the scene needs up to {_count(steps)} time steps ({_count(turn_on)} turn-on at "
            f"most + {_count(dynamic)} dynamic, dt = {dt:.4g} s); this service runs at most "
            f"{settings.max_steps:,} (TSUNAMI2D_MAX_STEPS); shorten run.duration or "
            "run.turn_on.max_time, or raise run.safety_factor",
        )
    size = result_size(si, est)
    if size["total"] > settings.max_result_bytes:
        detail, field = result_size_detail(si, size, settings.max_result_bytes, _what(est))
        raise _over_field(
            "max_result_bytes", size["total"], settings.max_result_bytes, detail, field
        )
    wall = float(est.wall_time)  # upper bound: the turn-on at its max_time
    if wall > settings.max_estimated_run_time:
        raise _over_field(
            "max_estimated_run_time",
            wall,
            settings.max_estimated_run_time,
            _run_time_detail(si, est, settings, steps),
            ["run", "duration"],
        )
    return {
        "discs": est.n_discs,
        "sph_particles": est.n_sph_particles,
        "elements": est.n_elements,
        "time_step": dt,
        "critical_time_step": float(dtc),
        "turn_on_steps_max": turn_on,
        "dynamic_steps": dynamic,
        "steps_max": steps,
        "duration": rc.duration,
        "turn_on_max_time": 0.0 if rc.turn_on.skip or est.n_sph_particles else rc.turn_on.max_time,
        "particle_steps_max": n * steps,
        "frames": size["frames"],
        "samples": size["samples"],
        "result_bytes": size["total"],
        "wall_time_max": wall,
        "wall_time_expected": float(est.expected_wall_time),
        "throughput": est.throughput,
    }


def _over_field(name: str, value: float, limit: float, detail: str, field: list[Any]) -> Problem:
    loc = [*SCENE_LOC, *field]
    doc = over_limit(name, value, limit, detail)
    doc.extra["errors"] = [{"loc": loc, "msg": f"over {name}", "type": "value_error"}]
    return doc


def _run_time_detail(si: Any, est: Any, settings: Settings, steps: int) -> str:
    """Why the run is too long, and the run.duration that would fit."""
    limit = settings.max_estimated_run_time
    per_step = est.wall_time / max(steps, 1)  # s, the engine's throughput at this size
    fit = int(limit / per_step) - est.max_turn_on_steps if per_step > 0 else 0
    if fit >= 1:
        fix = f"shorten run.duration to at most {fit * est.dt:.3g} s (SI)"
    else:
        fix = "the turn-on alone would take longer: shorten run.turn_on.max_time"
    return (
        f"the run would take up to about {seconds_text(est.wall_time)} "
        f"({_count(est.particle_steps)} particle-steps: {_what(est)} x {_count(steps)} steps, "
        f"throughput {est.throughput}); this service admits runs of at most "
        f"{seconds_text(limit)} (TSUNAMI2D_MAX_ESTIMATED_RUN_TIME); {fix}, use {_finer(si)}, "
        "or raise run.safety_factor"
    )


def limited_estimate(scene: Any, settings: Settings) -> dict[str, Any]:
    """The estimate of a validated scene (in its own units) after every limit: raises
    :class:`Problem` (422 ``scene-over-limit`` naming the limit and the field, or 422
    ``invalid-scene`` when the engine cannot build the model)."""
    from tsunami2d.scene import to_si

    if scene.run.duration > settings.max_simulated_time:
        raise over_limit(
            "max_simulated_time",
            scene.run.duration,
            settings.max_simulated_time,
            f"run.duration is {scene.run.duration:g} s; this service simulates at most "
            f"{settings.max_simulated_time:g} s (TSUNAMI2D_MAX_SIMULATED_TIME)",
        )
    try:
        return estimate(to_si(scene), settings)
    except ValidationError as exc:
        raise invalid_scene(exc) from None
    except ValueError as exc:  # the engine could not build the model (e.g. an empty fill)
        raise Problem(
            422,
            "Invalid scene",
            f"the model cannot be built from this scene: {exc}",
            type=INVALID_SCENE,
            errors=[{"loc": list(SCENE_LOC), "msg": str(exc), "type": "value_error"}],
        ) from None


def admit(scene_data: Any, settings: Settings) -> Admitted:
    """Validate ``scene_data`` (a dict) and check it against the limits.

    Raises :class:`Problem`: 422 ``invalid-scene`` with the pydantic error locations (under
    ``inputs.scene``) or 422 ``scene-over-limit`` naming the limit.
    """
    import tsunami2d
    from tsunami2d.scene import parse_scene

    if not isinstance(scene_data, dict):
        raise Problem(
            422,
            "Invalid scene",
            "inputs.scene must be a JSON object (the scene)",
            type=INVALID_SCENE,
            errors=[{"loc": list(SCENE_LOC), "msg": "expected an object", "type": "dict_type"}],
        )
    try:
        scene = parse_scene(scene_data, allow_files=False)  # no path from a request is read
    except ValidationError as exc:
        raise invalid_scene(exc) from None
    est = limited_estimate(scene, settings)
    canonical = canonical_json(scene)
    version = tsunami2d.__version__
    return Admitted(canonical, scene_hash(canonical, version), version, est)
