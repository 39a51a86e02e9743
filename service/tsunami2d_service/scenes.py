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

from pydantic import ValidationError

from .problems import INVALID_SCENE, SCENE_OVER_LIMIT, Problem, validation_errors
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
    return Problem(
        422,
        "Invalid scene",
        f"the scene is not valid ({exc.error_count()} problem(s))",
        type=INVALID_SCENE,
        errors=validation_errors(list(exc.errors()), SCENE_LOC),
    )


def over_limit(what: str, value: float, limit: float, detail: str) -> Problem:
    return Problem(
        422,
        "Scene over the limits of this service",
        detail,
        type=SCENE_OVER_LIMIT,
        limit={"name": what, "value": value, "maximum": limit},
    )


def _rough_disc_count(si: Any) -> int:
    from tsunami2d.scene.packing import count_estimate

    n = 0
    for body in si.bodies:
        if body.fill is not None:
            n += count_estimate(body.fill.polygon, body.fill.radius, body.fill.packing)
        elif body.discs is not None:
            n += len(body.discs)
    return n


def estimate(si: Any, settings: Settings) -> dict[str, Any]:
    """Disc count, time step and steps of an SI scene; raises :class:`Problem` (422) as soon
    as one exceeds the limits."""
    from tsunami2d.setup.model import build_model
    from tsunami2d.setup.timestep import time_step

    rough = _rough_disc_count(si)
    if rough > 1.5 * settings.max_discs + 1000:
        raise over_limit(
            "max_discs",
            rough,
            settings.max_discs,
            f"the scene would have about {rough:,} discs; this service takes at most "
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
    dt, dtc = time_step(si, model)  # the engine's own choice of step
    rc = si.run
    if not (dt > 0 and math.isfinite(dt)):
        raise Problem(
            422,
            "Invalid scene",
            "no finite time step follows from the scene's materials",
            type=INVALID_SCENE,
            errors=[
                {
                    "loc": [*SCENE_LOC, "run", "time_step"],
                    "msg": "no finite time step",
                    "type": "value_error",
                }
            ],
        )
    dynamic = int(math.ceil(rc.duration / dt - 1e-9))
    turn_on = 1 if rc.turn_on.skip else int(math.ceil(rc.turn_on.max_time / dt))
    steps = dynamic + turn_on
    if steps > settings.max_steps:
        raise over_limit(
            "max_steps",
            steps,
            settings.max_steps,
            f"the scene needs up to {steps:,} time steps ({turn_on:,} turn-on at most + "
            f"{dynamic:,} dynamic, dt = {dt:.4g} s); this service runs at most "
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
