"""Parameter sweeps: the process ``tsunami2d-sweep``.

Input: a base ``scene`` and a ``grid`` mapping dotted paths into the scene to the values to
try, either a non-empty list or a range ``{"start": a, "stop": b, "num": n}`` (``n`` values,
both ends included) or ``{"start": a, "stop": b, "step": h}`` (a, a + h, ... up to b). The
sweep is the Cartesian product of the grid: one child job (process ``tsunami2d``) per point,
each admitted exactly like a single submission (validation, limits, reuse of an identical
result), all inserted with the sweep in one transaction.

Paths address the scene with every default filled in (its canonical JSON, in the scene's own
units): ``run.duration``, ``materials.water.density``, ``bodies.0.fill.radius``; a list item
is an index or the ``name`` of the item (``bodies.rock.fill.radius``,
``elements.cliff.corners``). A path that names nothing in the scene is a 422 at
``["inputs", "grid", <path>]``.

Storage: the sweep's row holds the base scene (canonical JSON) once; each point's row holds
only its overrides, ``[keys, value]`` pairs as the point's canonical scene spells them
(:func:`job_scene` rebuilds the point's canonical JSON from them). Admission validates a point
with the base's validated parts reused (pydantic takes a model instance as it is), so its cost
grows with what the point changes, plus the engine's estimate of the point.

The sweep's row is never run; the scheduler settles it (:func:`settle`): while points are
unfinished its progress is the mean of theirs; once all have finished it writes
``sweep.json`` (a table of every point: parameters, status, maximum run-up and inundation per
shore, peak normal and horizontal force per wall) and, if matplotlib is installed,
``sweep-runup.png`` (maximum run-up against each swept parameter), then ``manifest.json``.
The sweep is ``successful`` if at least one point is, else ``failed``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from .cost import size_text
from .jobs.store import UNFINISHED, IdempotencyConflict, Job, JobStore, QueueFull
from .outputs import (
    complete_outputs,
    link_results,
    read_json,
    remove_results,
    write_json_atomic,
    write_manifest,
)
from .problems import INVALID_REQUEST, SCENE_OVER_LIMIT, Problem, too_many_jobs
from .scenes import Admitted, canonical_json, invalid_scene, limited_estimate, scene_hash

SWEEP_PROCESS_ID = "tsunami2d-sweep"
SWEEP_FILE = "sweep.json"
PLOT_FILE = "sweep-runup.png"
#: Output id -> file of a finished sweep.
SWEEP_OUTPUTS = {"sweep": SWEEP_FILE, "sweep-plot": PLOT_FILE}
MAX_RANGE_VALUES = 10_000


def _error(loc: list[Any], msg: str, kind: str = "value_error") -> dict[str, Any]:
    return {"loc": loc, "msg": msg, "type": kind}


def _invalid(errors: list[dict[str, Any]]) -> Problem:
    return Problem(
        422,
        "Invalid sweep",
        f"the sweep request is not valid ({len(errors)} problem(s))",
        type=INVALID_REQUEST,
        errors=errors,
    )


# -- the grid --------------------------------------------------------------------------------------


def _range_values(spec: dict[str, Any], loc: list[Any]) -> tuple[list[Any], list[dict[str, Any]]]:
    errors = []
    unknown = sorted(set(spec) - {"start", "stop", "num", "step"})
    for key in unknown:
        errors.append(_error([*loc, key], "unknown key; a range has start, stop and num or step"))
    for key in ("start", "stop"):
        v = spec.get(key)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            errors.append(_error([*loc, key], "a finite number is required", "missing"))
    has_num, has_step = "num" in spec, "step" in spec
    if has_num == has_step:
        errors.append(_error(loc, "a range needs exactly one of num or step"))
    if errors:
        return [], errors
    start, stop = float(spec["start"]), float(spec["stop"])
    if has_num:
        num = spec["num"]
        if not isinstance(num, int) or isinstance(num, bool) or not 1 <= num <= MAX_RANGE_VALUES:
            return [], [_error([*loc, "num"], f"an integer from 1 to {MAX_RANGE_VALUES}")]
        if num == 1:
            return [start], []
        return [start + (stop - start) * i / (num - 1) for i in range(num)], []
    step = spec["step"]
    if not isinstance(step, (int, float)) or isinstance(step, bool) or not step > 0:
        return [], [_error([*loc, "step"], "a positive number is required")]
    if stop < start:
        return [], [_error([*loc, "stop"], "stop must not be below start when step is given")]
    n = int(math.floor((stop - start) / step * (1 + 1e-12))) + 1
    if n > MAX_RANGE_VALUES:
        return [], [_error([*loc, "step"], f"the range has {n} values; at most {MAX_RANGE_VALUES}")]
    return [start + i * step for i in range(n)], []


def _step_into(node: Any, segment: str) -> tuple[bool, Any, Any]:
    """(found, container key, child) of one path segment in ``node``."""
    if isinstance(node, dict):
        if segment in node:
            return True, segment, node[segment]
        return False, None, None
    if isinstance(node, list):
        if segment.lstrip("-").isdigit():
            i = int(segment)
            if 0 <= i < len(node):
                return True, i, node[i]
            return False, None, None
        for i, item in enumerate(node):
            if isinstance(item, dict) and item.get("name") == segment:
                return True, i, item
    return False, None, None


def resolve(scene: Any, path: str) -> tuple[bool, str]:
    """Whether ``path`` names something in ``scene`` (and, if not, why)."""
    node = scene
    done: list[str] = []
    for segment in path.split("."):
        found, _, child = _step_into(node, segment)
        if not found:
            where = ".".join(done) or "the scene"
            what = "no item" if isinstance(node, list) else "no field"
            return False, f"{where} has {what} {segment!r}"
        done.append(segment)
        node = child
    return True, ""


def assign(scene: Any, path: str, value: Any) -> None:
    """Set ``path`` (which must exist, see :func:`resolve`) to ``value`` in place."""
    node = scene
    segments = path.split(".")
    for segment in segments[:-1]:
        _, _, node = _step_into(node, segment)
    _, key, _ = _step_into(node, segments[-1])
    node[key] = value


@dataclass(frozen=True)
class Grid:
    """The parsed grid: paths in order and the values of each."""

    paths: list[str]
    values: list[list[Any]]

    @property
    def size(self) -> int:
        return math.prod(len(v) for v in self.values)

    def points(self) -> list[dict[str, Any]]:
        return [
            dict(zip(self.paths, combo, strict=True)) for combo in itertools.product(*self.values)
        ]


def parse_grid(grid: Any, base: dict[str, Any]) -> Grid:
    """The grid of a request, checked against the base scene (its canonical dict); raises
    :class:`Problem` 422 with the location of every problem."""
    loc = ["inputs", "grid"]
    if not isinstance(grid, dict):
        raise _invalid(
            [_error(loc, "the grid must be an object {dotted path: values}", "dict_type")]
        )
    if not grid:
        raise _invalid([_error(loc, "the grid is empty: give at least one parameter", "too_short")])
    errors: list[dict[str, Any]] = []
    paths, values = [], []
    for path, spec in grid.items():
        here = [*loc, path]
        if not path or any(not s for s in path.split(".")):
            errors.append(_error(here, "a dotted path like run.duration is required"))
            continue
        ok, why = resolve(base, path)
        if not ok:
            errors.append(_error(here, f"the path does not exist in the scene: {why}"))
            continue
        if isinstance(spec, list):
            if not spec:
                errors.append(_error(here, "the list of values is empty", "too_short"))
                continue
            vals = list(spec)
        elif isinstance(spec, dict):
            vals, errs = _range_values(spec, here)
            if errs:
                errors.extend(errs)
                continue
        else:
            errors.append(_error(here, "give a list of values or a range {start, stop, num}"))
            continue
        paths.append(path)
        values.append(vals)
    if errors:
        raise _invalid(errors)
    return Grid(paths, values)


# -- points: the base scene once, each point as its overrides -------------------------------------


def _dumps(value: Any) -> str:
    """JSON as :func:`.scenes.canonical_json` writes it (keys sorted, no whitespace)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def resolve_keys(scene: Any, path: str) -> list[Any]:
    """The container keys (dict keys, list indices) that ``path`` (which must exist, see
    :func:`resolve`) names in ``scene``."""
    node, keys = scene, []
    for segment in path.split("."):
        _, key, node = _step_into(node, segment)
        keys.append(key)
    return keys


def _with(node: Any, keys: Sequence[Any], value: Any) -> Any:
    """``node`` with the item at ``keys`` set to ``value``: only the containers on the way
    are copied, everything else is shared with ``node``."""
    if not keys:
        return value
    copy: Any = list(node) if isinstance(node, list) else dict(node)
    copy[keys[0]] = _with(node[keys[0]], keys[1:], value)
    return copy


def apply_overrides(base: Any, overrides: Iterable[Sequence[Any]]) -> Any:
    """The base scene (a canonical dict, left unchanged) with each ``(keys, value)`` set."""
    out = base
    for keys, value in overrides:
        out = _with(out, list(keys), value)
    return out


def _trie(key_lists: Iterable[Sequence[Any]]) -> dict[Any, Any]:
    """The overridden keys as a tree; None marks an item replaced whole."""
    root: dict[Any, Any] = {}
    for keys in key_lists:
        node: dict[Any, Any] | None = root
        for k in keys[:-1]:
            assert node is not None
            child = node.setdefault(k, {})
            if child is None:  # an outer item is replaced whole already
                break
            node = child
        else:
            assert node is not None
            node[keys[-1]] = None
    return root


_FIELDS: dict[type, dict[str, str]] = {}


def _fields(cls: type[BaseModel]) -> dict[str, str]:
    """A model's canonical (alias) keys -> its attribute names."""
    names = _FIELDS.get(cls)
    if names is None:
        names = {
            (f.serialization_alias or f.alias or name): name for name, f in cls.model_fields.items()
        }
        _FIELDS[cls] = names
    return names


def _reuse_validated(raw: Any, model: Any, touched: dict[Any, Any] | None) -> Any:
    """``raw`` (part of a point's canonical dict) with every part that no override touches
    replaced by the base's validated object, so that pydantic validates only what the point
    changed (it takes a model instance as it is); ``touched``: the overridden keys below here
    (None: this part is replaced whole and validated afresh)."""
    if touched is None:
        return raw
    if isinstance(model, BaseModel) and isinstance(raw, dict):
        names = _fields(type(model))
        return {
            k: _reuse_validated(v, getattr(model, names[k]), touched[k])
            if k in touched
            else getattr(model, names[k])
            for k, v in raw.items()
        }
    if isinstance(model, dict) and isinstance(raw, dict):
        return {
            k: _reuse_validated(v, model[k], touched[k]) if k in touched else model[k]
            for k, v in raw.items()
        }
    if isinstance(model, (list, tuple)) and isinstance(raw, list) and len(model) == len(raw):
        return [
            _reuse_validated(v, model[i], touched[i]) if i in touched else model[i]
            for i, v in enumerate(raw)
        ]
    return raw


def _same(new: Any, old: Any) -> bool:
    """Whether validation kept ``old`` (the base's validated part) as it was in ``new``."""
    if isinstance(old, BaseModel):
        return new is old
    if isinstance(old, (list, tuple)):
        return (
            isinstance(new, (list, tuple))
            and len(new) == len(old)
            and all(_same(a, b) for a, b in zip(new, old, strict=True))
        )
    if isinstance(old, dict):
        return (
            isinstance(new, dict)
            and new.keys() == old.keys()
            and all(_same(new[k], old[k]) for k in old)
        )
    return bool(new == old)


def _get(node: Any, keys: Sequence[Any]) -> Any:
    for k in keys:
        node = node[k]
    return node


@dataclass(frozen=True)
class BaseScene:
    """A sweep's base scene: canonical JSON and dict, the same validated (its parts are the
    points' unchanged parts) and each top-level field's canonical JSON."""

    canonical: str
    data: dict[str, Any]
    scene: Any
    texts: dict[str, str]

    @classmethod
    def of(cls, scene: Any) -> BaseScene:
        from tsunami2d.scene import parse_scene

        canonical = canonical_json(scene)
        data = json.loads(canonical)
        # Validated again from the canonical dict, as each point is built from it: the same
        # fields set, so the points' reused parts are exactly what a point parsed whole has.
        validated = parse_scene(data, allow_files=False)
        return cls(canonical, data, validated, {k: _dumps(v) for k, v in data.items()})


def admit_point(
    base: BaseScene, overrides: list[tuple[list[Any], Any]], settings: Any
) -> tuple[Admitted, list[tuple[list[Any], Any]] | None]:
    """Admit one point: the base with ``overrides`` (``(keys, value)`` pairs) applied,
    validated and checked against the limits like a single job. Returns its admission and
    its overrides as its canonical scene spells them, or None when those do not rebuild the
    canonical scene exactly (the point's row then keeps the whole scene). Raises
    :class:`Problem` (422) like :func:`.scenes.admit`."""
    from pydantic import ValidationError

    import tsunami2d
    from tsunami2d.scene import parse_scene

    data = apply_overrides(base.data, overrides)
    trie = _trie(keys for keys, _ in overrides)
    try:
        scene = parse_scene(_reuse_validated(data, base.scene, trie), allow_files=False)
    except ValidationError as exc:
        raise invalid_scene(exc) from None
    names = _fields(type(scene))
    touched = sorted(trie)
    dumped = scene.model_dump(mode="json", by_alias=True, include={names[k] for k in touched})
    kept = all(
        _same(getattr(scene, names[k]), getattr(base.scene, names[k]))
        for k in base.texts
        if k not in trie
    )
    if kept:  # the canonical JSON from the base's text of each field the point did not touch
        texts = {**base.texts, **{k: _dumps(dumped[k]) for k in touched}}
        canonical = "{" + ",".join(f"{json.dumps(k)}:{texts[k]}" for k in sorted(texts)) + "}"
    else:  # pragma: no cover - a validator rewrote an untouched part: dump it all
        canonical = canonical_json(scene)
    est = limited_estimate(scene, settings)
    version = tsunami2d.__version__
    admitted = Admitted(canonical, scene_hash(canonical, version), version, est)
    spelled = [(list(keys), _get(dumped, keys)) for keys, _ in overrides]
    rebuilt = apply_overrides(base.data, spelled)
    exact = kept and all(rebuilt[k] == dumped[k] for k in touched)
    return admitted, spelled if exact else None


def job_scene(store: JobStore, job: Job, bases: dict[str, Any] | None = None) -> str | None:
    """The canonical scene JSON of ``job``: its own, or for a sweep point stored as its
    overrides, the sweep's base with them applied (None if the sweep's row is gone).
    ``bases``: a cache of sweep id -> base dict, kept by the caller."""
    if job.overrides is None:
        return job.scene
    base = None if bases is None or job.parent is None else bases.get(job.parent)
    if base is None:
        parent = store.get(job.parent) if job.parent is not None else None
        if parent is None:
            return None
        base = json.loads(parent.scene)
        if bases is not None:
            bases.clear()  # points are claimed sweep by sweep: one base is enough
            bases[parent.id] = base
    return _dumps(apply_overrides(base, job.overrides))


# -- submission ------------------------------------------------------------------------------------


def sweep_inputs(data: dict[str, Any]) -> tuple[Any, Any]:
    """The ``scene`` and ``grid`` inputs of an execute request of the sweep process."""
    inputs = data.get("inputs")
    if not isinstance(inputs, dict):
        raise _invalid([_error(["inputs"], 'the request needs "inputs": {"scene", "grid"}')])
    errors = []
    unknown = sorted(set(inputs) - {"scene", "grid"})
    for key in unknown:
        errors.append(_error(["inputs", key], "unknown input; this process takes scene and grid"))
    for key in ("scene", "grid"):
        if key not in inputs:
            errors.append(_error(["inputs", key], f"the input {key!r} is missing", "missing"))
    if errors:
        raise _invalid(errors)
    scene = inputs["scene"]
    if (
        isinstance(scene, dict)
        and set(scene) <= {"value", "mediaType", "schema"}
        and "value" in scene
    ):
        scene = scene["value"]
    return scene, inputs["grid"]


def _point_problem(exc: Problem, params: dict[str, Any], index: int) -> Problem:
    """A point's 422, located at the grid and naming the point."""
    body = dict(exc.extra)
    detail = f"sweep point {index} {json.dumps(params)}: {exc.detail}"
    errors = body.get("errors") or []
    for e in errors:
        e["point"] = index
        e["parameters"] = params
    return Problem(exc.status, exc.title, detail, type=exc.type, **body)


def submit_sweep(
    services: Any,
    owner: str,
    data: dict[str, Any],
    rhash: str,
    idempotency_key: str | None,
    client: str | None = None,
) -> Job:
    """Create the sweep of an execute request and its points (one transaction); ``client``
    as for :func:`.submission.submit`."""
    from pydantic import ValidationError

    import tsunami2d
    from tsunami2d.scene import parse_scene

    settings, store, scheduler = services.settings, services.store, services.scheduler
    scene_data, grid_data = sweep_inputs(data)
    if not isinstance(scene_data, dict):
        raise _invalid([_error(["inputs", "scene"], "the scene must be an object", "dict_type")])
    try:
        base = BaseScene.of(parse_scene(scene_data, allow_files=False))
    except ValidationError as exc:
        raise invalid_scene(exc) from None
    grid = parse_grid(grid_data, base.data)
    if grid.size > settings.max_sweep_points:
        raise Problem(
            422,
            "Sweep over the limits of this service",
            f"the grid has {grid.size:,} points; this service runs at most "
            f"{settings.max_sweep_points:,} per sweep (TSUNAMI2D_MAX_SWEEP_POINTS)",
            type=SCENE_OVER_LIMIT,
            limit={
                "name": "max_sweep_points",
                "value": grid.size,
                "maximum": settings.max_sweep_points,
            },
        )
    # Each path is resolved on the base once: a point that renames an item (bodies.rock.name)
    # still finds the items its other paths name.
    keys = {path: resolve_keys(base.data, path) for path in grid.paths}
    sweep_id = str(uuid.uuid4())
    admitted: dict[str, tuple[Admitted, Any]] = {}
    children: list[dict[str, Any]] = []
    linked: list[Path] = []
    try:
        for index, params in enumerate(grid.points()):
            try:
                adm, spelled = admit_point(
                    base, [(keys[p], v) for p, v in params.items()], settings
                )
            except Problem as exc:
                raise _point_problem(exc, params, index) from None
            adm, spelled = admitted.setdefault(adm.scene_hash, (adm, spelled))
            child_id = str(uuid.uuid4())
            row: dict[str, Any] = {
                "job_id": child_id,
                "owner": owner,
                "process_id": "tsunami2d",
                # The base is in the sweep's row: a point keeps only what it changes.
                "scene": adm.canonical if spelled is None else "",
                "overrides": spelled,
                "scene_hash": adm.scene_hash,
                "engine_version": adm.engine_version,
                "estimate": adm.estimate,
                "parent": sweep_id,
                "point": index,
                "params": params,
                "message": f"queued (sweep point {index + 1} of {grid.size})",
            }
            reused = _reuse(store, scheduler, adm, owner) if settings.reuse_results else None
            if reused is not None:
                source_id, outputs = reused
                target = scheduler.job_dir(child_id)
                try:
                    with scheduler.leases.holding(source_id):  # not deleted while linked
                        link_results(scheduler.job_dir(source_id), target)
                except (OSError, Problem):
                    remove_results(target)
                else:
                    linked.append(target)
                    row.update(
                        status="successful",
                        progress=100.0,
                        reused_from=source_id,
                        outputs=outputs,
                        message="successful: result reused from an identical scene run "
                        f"earlier (engine {adm.engine_version}); not recomputed",
                    )
            children.append(row)
        estimates = [c["estimate"] for c in children]
        estimate = {
            "points": len(children),
            "parameters": grid.paths,
            "discs_max": max(e["discs"] for e in estimates),
            "steps_max_total": sum(e["steps_max"] for e in estimates),
            "particle_steps_max_total": sum(e["particle_steps_max"] for e in estimates),
            "result_bytes_total": sum(e["result_bytes"] for e in estimates),
            "wall_time_max_total": sum(e["wall_time_max"] for e in estimates),
        }
        _check_quota(estimate["result_bytes_total"], settings)
        sweep_hash = hashlib.sha256(
            json.dumps({"scene": base.canonical, "grid": grid_data}, sort_keys=True).encode()
        ).hexdigest()
        job = store.insert(
            job_id=sweep_id,
            owner=owner,
            process_id=SWEEP_PROCESS_ID,
            scene=base.canonical,
            scene_hash=sweep_hash,
            engine_version=tsunami2d.__version__,
            idempotency_key=idempotency_key,
            request_hash=rhash,
            estimate=estimate,
            status="running",
            message=f"{len(children)} points queued",
            params={"grid": grid_data, "paths": grid.paths},
            max_unfinished=settings.max_queued_jobs_per_client,
            client=client,
            children=children,
        )
    except BaseException as exc:
        for target in linked:
            remove_results(target)
        if isinstance(exc, QueueFull):
            raise too_many_jobs(
                exc.count, settings.max_queued_jobs_per_client, client, "jobs or sweeps"
            ) from None
        if isinstance(exc, IdempotencyConflict):
            raise
        raise
    scheduler.wake()
    return job


def _check_quota(total: int, settings: Any) -> None:
    """422 when the sweep's results could never be kept within the disk quota."""
    quota = settings.retention_max_bytes
    if quota and total > quota:
        raise Problem(
            422,
            "Sweep over the limits of this service",
            f"the sweep's results would take about {size_text(total)} together; this service "
            f"keeps at most {size_text(quota)} of results (TSUNAMI2D_RETENTION_MAX_BYTES); "
            "sweep fewer points, or record less per point (outputs)",
            type=SCENE_OVER_LIMIT,
            limit={"name": "retention_max_bytes", "value": total, "maximum": quota},
            errors=[
                {
                    "loc": ["inputs", "grid"],
                    "msg": "results over the disk quota",
                    "type": "value_error",
                }
            ],  # fmt: skip
        )


def _reuse(
    store: JobStore, scheduler: Any, adm: Admitted, owner: str
) -> tuple[str, list[str]] | None:
    # Only the owner's own results (see submission._reuse).
    previous = store.reusable(adm.scene_hash, owner)
    if previous is None:
        return None
    outputs = complete_outputs(scheduler.job_dir(previous.id))
    return None if outputs is None else (previous.id, outputs)


# -- settling --------------------------------------------------------------------------------------


def _finite(v: Any) -> float | None:
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None


def point_row(child: Job, jobs_dir: Path) -> dict[str, Any]:
    """One row of the sweep table: the point's parameters, status and result maxima."""
    row: dict[str, Any] = {
        "point": child.point,
        "jobID": child.id,
        "status": child.status,
        "parameters": child.params or {},
        "runup": {},
        "walls": {},
    }
    if child.status != "successful":
        row["message"] = child.message
        return row
    d = jobs_dir / child.id
    try:
        shores = read_json(d / "runup.json")["shores"]
        row["runup"] = {
            name: {
                "max_elevation": _finite(s.get("max_elevation")),
                "max_inundation": _finite(s.get("max_inundation")),
            }
            for name, s in shores.items()
        }
    except (OSError, ValueError, KeyError):
        pass
    try:
        structures = read_json(d / "wall-forces.json")["structures"]
        row["walls"] = {
            name: {
                "peak_normal_force": _finite(w["peak_normal_force"]["value"]),
                "peak_horizontal_force": _finite(w["peak_horizontal_force"]["value"]),
            }
            for name, w in structures.items()
        }
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return row


def settle(store: JobStore, sweep: Job, jobs_dir: Path) -> bool:
    """Update a running sweep from its points; finish it once all have finished. True if it
    was finished now."""
    children = store.children(sweep.id)
    n = len(children)
    counts = {
        s: sum(c.status == s for c in children)
        for s in ("accepted", "running", "successful", "failed", "dismissed")
    }
    done = n - counts["accepted"] - counts["running"]
    if any(c.status in UNFINISHED for c in children):
        progress = sum(100.0 if c.status not in UNFINISHED else c.progress for c in children)
        store.set_progress(
            sweep.id,
            progress / max(n, 1),
            f"{done} of {n} points finished ({counts['successful']} successful, "
            f"{counts['failed']} failed, {counts['dismissed']} dismissed); "
            f"{counts['running']} running, {counts['accepted']} queued",
        )
        return False
    sweep_dir = jobs_dir / sweep.id
    sweep_dir.mkdir(parents=True, exist_ok=True)
    paths = list((sweep.params or {}).get("paths", []))
    table = {
        "parameters": paths,
        "units": {
            "max_elevation": "m",
            "max_inundation": "m",
            "peak_normal_force": "N/m",
            "peak_horizontal_force": "N/m",
            "parameters": "the scene's own units",
        },
        "points": [point_row(c, jobs_dir) for c in children],
    }
    write_json_atomic(sweep_dir / SWEEP_FILE, table)
    outputs = ["sweep"]
    if _plot(table, sweep_dir / PLOT_FILE):
        outputs.append("sweep-plot")
    write_manifest(sweep_dir, {"outputs": outputs, "sweep": True})
    summary = (
        f"{counts['successful']} of {n} points successful, {counts['failed']} failed, "
        f"{counts['dismissed']} dismissed"
    )
    if counts["successful"] > 0:
        return store.finish(
            sweep.id, sweep.attempt, "successful", f"finished: {summary}", outputs=outputs
        )
    return store.finish(
        sweep.id,
        sweep.attempt,
        "failed",
        f"failed: no point of the sweep succeeded ({summary})",
        error={"title": "Sweep failed", "detail": f"no point succeeded: {summary}"},
        outputs=outputs,
    )


def _plot(table: dict[str, Any], path: Path) -> bool:
    """Maximum run-up of each shore against each swept parameter (PNG); False without
    matplotlib or without any run-up recorded."""
    rows = [r for r in table["points"] if r["status"] == "successful" and r["runup"]]
    paths = table["parameters"]
    if not rows or not paths:
        return False
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    shores = sorted({s for r in rows for s in r["runup"]})
    fig, axes = plt.subplots(1, len(paths), figsize=(4.5 * len(paths), 3.6), squeeze=False)
    for ax, p in zip(axes[0], paths, strict=True):
        raw = [r["parameters"].get(p) for r in rows]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)
        labels = sorted({json.dumps(v) for v in raw}) if not numeric else []
        xs = [float(v) if numeric else labels.index(json.dumps(v)) for v in raw]
        for shore in shores:
            ys = [r["runup"].get(shore, {}).get("max_elevation") for r in rows]
            pts = sorted((x, y) for x, y in zip(xs, ys, strict=True) if y is not None)
            if pts:
                ax.plot([a for a, _ in pts], [b for _, b in pts], "o-", label=shore, ms=4)
        if not numeric:
            ax.set_xticks(range(len(labels)), labels, rotation=30)
        ax.set_xlabel(p)
        ax.set_ylabel("max run-up (m)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize="small")
    fig.suptitle("Sweep: maximum run-up against each parameter")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    tmp.replace(path)
    return True


def sweep_csv(table: dict[str, Any]) -> str:
    """The sweep table as CSV: point, jobID, status, each parameter, then per shore the
    maximum run-up and inundation (m) and per wall the peak normal and horizontal force
    (N/m); empty where not recorded."""
    import csv
    import io

    points = table["points"]
    shores = sorted({s for r in points for s in r.get("runup", {})})
    walls = sorted({w for r in points for w in r.get("walls", {})})
    header = ["point", "jobID", "status", *table["parameters"]]
    for s in shores:
        header += [f"{s}.max_runup_m", f"{s}.max_inundation_m"]
    for w in walls:
        header += [f"{w}.peak_normal_force_N_per_m", f"{w}.peak_horizontal_force_N_per_m"]
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(header)

    def num(v: Any) -> str:
        return "" if v is None else repr(float(v))

    for r in points:
        params = r.get("parameters", {})
        line = [r["point"], r["jobID"], r["status"]]
        line += [
            json.dumps(params.get(p))
            if not isinstance(params.get(p), (int, float))
            else params.get(p)
            for p in table["parameters"]
        ]
        for s in shores:
            v = r.get("runup", {}).get(s, {})
            line += [num(v.get("max_elevation")), num(v.get("max_inundation"))]
        for w in walls:
            v = r.get("walls", {}).get(w, {})
            line += [num(v.get("peak_normal_force")), num(v.get("peak_horizontal_force"))]
        out.writerow(line)
    return buf.getvalue()
