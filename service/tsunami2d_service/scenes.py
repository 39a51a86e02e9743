"""Admission of a scene: validate, canonicalise, estimate its cost, check it against the limits.

Everything here happens before a job is queued, so an over-limit scene costs nothing but this
check. The disc count comes from :func:`tsunami2d.setup.model.build_model` on the SI scene (after a
cheap area estimate that turns away absurd scenes before any packing is built); the number of
steps from :func:`tsunami2d.setup.model.critical_time_step` and ``run.safety_factor`` (or the fixed
``run.time_step``), counting the turn-on at its ``max_time`` (its worst case).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ValidationError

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


def _rough_disc_count(si: Any, settings: Settings) -> int:
    from tsunami2d.scene.packing import count_estimate

    n = 0
    for k, body in enumerate(si.bodies):
        if body.fill is not None:
            try:
                n += count_estimate(body.fill.polygon, body.fill.radius, body.fill.packing)
            except (ZeroDivisionError, OverflowError):
                # The radius is so small that area / radius**2 leaves the range of a double
                # (radius**2 underflows to 0, or the count to inf): far too many discs.
                loc = [*SCENE_LOC, "bodies", k, "fill", "radius"]
                raise Problem(
                    422,
                    "Scene over the limits of this service",
                    f"{where(loc)} ({body.fill.radius:.3g} m in SI) is too small for its polygon: "
                    "the fill would have more discs than a double can count; this service "
                    f"takes at most {settings.max_discs:,} (TSUNAMI2D_MAX_DISCS); use a "
                    "larger radius",
                    type=SCENE_OVER_LIMIT,
                    limit={"name": "max_discs", "value": None, "maximum": settings.max_discs},
                    errors=[{"loc": loc, "msg": "radius too small", "type": "value_error"}],
                ) from None
        elif body.discs is not None:
            n += len(body.discs)
    return n


def _count(n: int) -> str:
    return f"{n:,}" if n < 10**9 else f"{n:.2e}"  # no 200-digit numbers in a detail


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


def _check_masses(model: Any) -> None:
    """422 naming the material whose discs' mass overflows (density x area beyond a double):
    nothing downstream (time step, estimate, the stored job) can hold an infinite mass."""
    bad = ~np.isfinite(model.mass)
    if bad.any():
        name = model.material_names[int(model.mat[int(np.argmax(bad))])]
        loc = [*SCENE_LOC, "materials", name]
        raise _no_finite_step(
            f"{where(loc)}: its density gives discs of infinite mass (density x disc area "
            "overflows a double); give a realistic density or unit_weight",
            loc,
        )


def estimate(si: Any, settings: Settings) -> dict[str, Any]:
    """Disc count, time step and steps of an SI scene; raises :class:`Problem` (422) as soon
    as one exceeds the limits."""
    from tsunami2d.setup.model import build_model
    from tsunami2d.setup.timestep import time_step

    rough = _rough_disc_count(si, settings)
    if rough > 1.5 * settings.max_discs + 1000:
        raise over_limit(
            "max_discs",
            rough,
            settings.max_discs,
            f"the scene would have about {_count(rough)} discs; this service takes at most "
            f"{settings.max_discs:,} (TSUNAMI2D_MAX_DISCS)",
        )
    model = build_model(si, settle_fills=False)  # a 'fluid' fill settles in the worker
    n = model.n_discs
    if n > settings.max_discs:
        raise over_limit(
            "max_discs",
            n,
            settings.max_discs,
            f"the scene has {n:,} discs; this service takes at most {settings.max_discs:,} "
            "(TSUNAMI2D_MAX_DISCS)",
        )
    _check_masses(model)
    try:
        dt, dtc = time_step(si, model)  # the engine's own choice of step
    except (OverflowError, ZeroDivisionError):  # a step so short its count leaves a double
        raise _steps_overflow(settings, "") from None
    rc = si.run
    if not (dt > 0 and math.isfinite(dt) and dtc > 0 and math.isfinite(dtc)):
        raise _no_finite_step(
            "no finite time step follows from the scene's materials (their masses and "
            "stiffnesses are out of range)",
            [*SCENE_LOC, "run", "time_step"],
        )
    dynamic_f = rc.duration / dt - 1e-9
    turn_on_f = 1.0 if rc.turn_on.skip else rc.turn_on.max_time / dt
    if not (math.isfinite(dynamic_f) and math.isfinite(turn_on_f)):  # dt tiny: ratios are inf
        raise _steps_overflow(settings, f" dt = {dt:.3g} s")
    dynamic = int(math.ceil(dynamic_f))
    turn_on = int(math.ceil(turn_on_f))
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
    return {
        "discs": n,
        "elements": model.n_elements,
        "time_step": dt,
        "critical_time_step": dtc,
        "turn_on_steps_max": turn_on,
        "dynamic_steps": dynamic,
        "steps_max": steps,
        "duration": rc.duration,
        "turn_on_max_time": 0.0 if rc.turn_on.skip else rc.turn_on.max_time,
        "particle_steps_max": n * steps,
    }


def admit(scene_data: Any, settings: Settings) -> Admitted:
    """Validate ``scene_data`` (a dict) and check it against the limits.

    Raises :class:`Problem`: 422 ``invalid-scene`` with the pydantic error locations (under
    ``inputs.scene``) or 422 ``scene-over-limit`` naming the limit.
    """
    import tsunami2d
    from tsunami2d.scene import parse_scene, to_si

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
    if scene.run.duration > settings.max_simulated_time:
        raise over_limit(
            "max_simulated_time",
            scene.run.duration,
            settings.max_simulated_time,
            f"run.duration is {scene.run.duration:g} s; this service simulates at most "
            f"{settings.max_simulated_time:g} s (TSUNAMI2D_MAX_SIMULATED_TIME)",
        )
    try:
        si = to_si(scene)
        est = estimate(si, settings)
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
    canonical = canonical_json(scene)
    version = tsunami2d.__version__
    return Admitted(canonical, scene_hash(canonical, version), version, est)
