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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .jobs.store import UNFINISHED, IdempotencyConflict, Job, JobStore, QueueFull
from .outputs import (
    MANIFEST,
    complete_outputs,
    link_results,
    read_json,
    remove_results,
    write_json_atomic,
)
from .problems import INVALID_REQUEST, SCENE_OVER_LIMIT, Problem, too_many_jobs
from .scenes import Admitted, admit, canonical_json, invalid_scene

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
        base_scene = parse_scene(scene_data, allow_files=False)
    except ValidationError as exc:
        raise invalid_scene(exc) from None
    base_canonical = canonical_json(base_scene)
    base = json.loads(base_canonical)
    grid = parse_grid(grid_data, base)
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
    sweep_id = str(uuid.uuid4())
    admitted: dict[str, Admitted] = {}
    children: list[dict[str, Any]] = []
    linked: list[Path] = []
    try:
        for index, params in enumerate(grid.points()):
            point_scene = json.loads(base_canonical)
            for path, value in params.items():
                assign(point_scene, path, value)
            key = json.dumps(point_scene, sort_keys=True)
            try:
                adm = admitted.get(key) or admit(point_scene, settings)
            except Problem as exc:
                raise _point_problem(exc, params, index) from None
            admitted[key] = adm
            child_id = str(uuid.uuid4())
            row: dict[str, Any] = {
                "job_id": child_id,
                "owner": owner,
                "process_id": "tsunami2d",
                "scene": adm.canonical,
                "scene_hash": adm.scene_hash,
                "engine_version": adm.engine_version,
                "estimate": adm.estimate,
                "parent": sweep_id,
                "point": index,
                "params": params,
                "message": f"queued (sweep point {index + 1} of {grid.size})",
            }
            reused = _reuse(store, scheduler, adm) if settings.reuse_results else None
            if reused is not None:
                source_id, outputs = reused
                target = scheduler.job_dir(child_id)
                try:
                    link_results(scheduler.job_dir(source_id), target)
                except OSError:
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
        }
        sweep_hash = hashlib.sha256(
            json.dumps({"scene": base_canonical, "grid": grid_data}, sort_keys=True).encode()
        ).hexdigest()
        job = store.insert(
            job_id=sweep_id,
            owner=owner,
            process_id=SWEEP_PROCESS_ID,
            scene=base_canonical,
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


def _reuse(store: JobStore, scheduler: Any, adm: Admitted) -> tuple[str, list[str]] | None:
    previous = store.reusable(adm.scene_hash)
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
    write_json_atomic(sweep_dir / MANIFEST, {"outputs": outputs, "sweep": True})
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
