"""GET /jobs/{jobID}/results and one route per output.

The JSON outputs are files the worker wrote next to the HDF5 file (see
:mod:`tsunami2d_service.outputs`); the routes only pick the file and, for CSV, reformat it.
The API process never opens the HDF5 file: it streams it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, JSONResponse, Response

from ..deps import OwnerDep, ServicesDep
from ..jobs.store import Job
from ..outputs import (
    OUTPUT_FILES,
    RESULT_FILE,
    SERIES_FILES,
    gauges_csv,
    read_json,
    runup_csv,
    wall_forces_csv,
)
from ..problems import NO_SUCH_OUTPUT, PROBLEM_JSON, Problem, job_dismissed, result_not_ready
from ..sweep import SWEEP_OUTPUTS, SWEEP_PROCESS_ID, sweep_csv
from ..views import JSON, failure, link
from .jobs import find_job
from .processes import OUTPUTS, SWEEP_OUTPUT_TITLES

router = APIRouter(tags=["Results"])

Format = Literal["json", "csv"]
OGC_RESULTS = "http://www.opengis.net/def/rel/ogc/1.0/results"
CSV = "text/csv; charset=utf-8"


def _finished(services: ServicesDep, owner: str, job_id: str, allow_failed: bool = False) -> Job:
    job = find_job(services, owner, job_id)
    if job.status in ("accepted", "running"):
        raise result_not_ready(job.id, job.status)
    if job.status == "dismissed":
        raise job_dismissed(job_id)
    if job.status == "failed" and not allow_failed:
        doc = failure(job)
        raise Problem(
            500,
            doc.pop("title"),
            doc.pop("detail"),
            type=doc.pop("type"),
            **{k: v for k, v in doc.items() if k != "status"},
        )
    return job


def _file(services: ServicesDep, job: Job, output: str) -> Path:
    if job.outputs is not None and output not in job.outputs:
        raise Problem(
            404,
            "No such output",
            f"job {job.id} has no {output!r} output: its scene did not record it "
            "(see outputs in the scene)",
            type=NO_SUCH_OUTPUT,
        )
    return services.scheduler.job_dir(job.id) / OUTPUT_FILES[output]


def _json_file(path: Path) -> FileResponse:
    return FileResponse(path, media_type=JSON)


@router.get("/jobs/{jobID}/results", summary="Links to the outputs of a successful job")
def results(
    jobID: str,
    request: Request,
    services: ServicesDep,  # noqa: N803
    owner: OwnerDep,
) -> dict[str, Any]:
    job = _finished(services, owner, jobID)
    base = f"/jobs/{job.id}/results/"
    doc = {}
    if job.process_id == SWEEP_PROCESS_ID:
        for name in job.outputs or ["sweep"]:
            title, media = SWEEP_OUTPUT_TITLES[name]
            entry = link(request, base + name, OGC_RESULTS, title, media)
            if name == "sweep":
                entry["alternate"] = f"{entry['href']}?format=csv"
            doc[name] = entry
        return doc
    for name in job.outputs or list(OUTPUTS):
        title, media = OUTPUTS[name]
        entry = link(
            request, base + name, "http://www.opengis.net/def/rel/ogc/1.0/results", title, media
        )
        if name in ("runup", "gauges", "wall-forces"):
            entry["alternate"] = f"{entry['href']}?format=csv"
        doc[name] = entry
    return doc


@router.get(
    "/jobs/{jobID}/results/runup",
    summary="Run-up per shore: maxima and time series (JSON or ?format=csv)",
)
def runup(
    jobID: str,
    services: ServicesDep,
    owner: OwnerDep,  # noqa: N803
    format: Format = "json",
) -> Response:
    path = _file(services, _finished(services, owner, jobID), "runup")
    if format == "csv":
        return Response(runup_csv(read_json(path)), media_type=CSV)
    return _json_file(path)


@router.get(
    "/jobs/{jobID}/results/wall-forces",
    summary="Wall forces per structure: peaks, times, impulse, moment, design check",
)
def wall_forces(
    jobID: str,  # noqa: N803
    services: ServicesDep,
    owner: OwnerDep,
    series: Annotated[bool, Query(description="add the time series")] = False,
    format: Format = "json",
) -> Response:
    job = _finished(services, owner, jobID)
    path = _file(services, job, "wall-forces")
    series_path = path.with_name(SERIES_FILES["wall-forces"])
    if format == "csv":
        return Response(wall_forces_csv(read_json(series_path)), media_type=CSV)
    if not series:
        return _json_file(path)
    doc = read_json(path)
    ts = read_json(series_path)["structures"]
    for name, entry in doc["structures"].items():
        entry["series"] = ts.get(name)
    return JSONResponse(doc, media_type=JSON)


@router.get(
    "/jobs/{jobID}/results/gauges",
    summary="Free-surface gauges: maxima and time series (JSON or ?format=csv)",
)
def gauges(
    jobID: str,
    services: ServicesDep,
    owner: OwnerDep,  # noqa: N803
    format: Format = "json",
) -> Response:
    path = _file(services, _finished(services, owner, jobID), "gauges")
    if format == "csv":
        return Response(gauges_csv(read_json(path)), media_type=CSV)
    return _json_file(path)


@router.get("/jobs/{jobID}/results/energy", summary="Energy budget time series")
def energy(jobID: str, services: ServicesDep, owner: OwnerDep) -> Response:  # noqa: N803
    return _json_file(_file(services, _finished(services, owner, jobID), "energy"))


@router.get(
    "/jobs/{jobID}/results/plan",
    summary="Physics plan and cost estimate (available from submission on)",
)
def plan(jobID: str, services: ServicesDep, owner: OwnerDep) -> Response:  # noqa: N803
    job = find_job(services, owner, jobID)
    if job.status == "dismissed":
        raise job_dismissed(jobID)
    import tsunami2d

    terms = tsunami2d.plan(json.loads(job.scene)).as_dict()
    return JSONResponse(
        {"terms": terms, "estimate": job.estimate, "engine_version": job.engine_version},
        media_type=JSON,
    )


@router.get(
    "/jobs/{jobID}/results/hdf5",
    summary="The HDF5 result file, streamed (also the partial file of a failed job)",
    response_class=FileResponse,
    responses={200: {"content": {"application/x-hdf5": {}}}},
)
def hdf5(jobID: str, services: ServicesDep, owner: OwnerDep) -> Response:  # noqa: N803
    job = _finished(services, owner, jobID, allow_failed=True)
    path = services.scheduler.job_dir(job.id) / RESULT_FILE
    if not path.is_file():
        if job.status == "failed":
            doc = failure(job)
            return JSONResponse(doc, status_code=500, media_type=PROBLEM_JSON)
        raise Problem(404, "No such output", f"job {job.id} has no HDF5 file", type=NO_SUCH_OUTPUT)
    return FileResponse(path, media_type="application/x-hdf5", filename=f"{job.id}.h5")


def _sweep_file(services: ServicesDep, owner: str, job_id: str, output: str) -> Path:
    job = _finished(services, owner, job_id)
    if job.process_id != SWEEP_PROCESS_ID or output not in (job.outputs or []):
        raise Problem(
            404,
            "No such output",
            f"job {job.id} has no {output!r} output"
            + (" (it is not a sweep)" if job.process_id != SWEEP_PROCESS_ID else ""),
            type=NO_SUCH_OUTPUT,
        )
    return services.scheduler.job_dir(job.id) / SWEEP_OUTPUTS[output]


@router.get(
    "/jobs/{jobID}/results/sweep",
    summary="A sweep's table: every point's parameters, status, run-up and wall-force peaks",
)
def sweep_table(
    jobID: str,
    services: ServicesDep,
    owner: OwnerDep,  # noqa: N803
    format: Format = "json",
) -> Response:
    path = _sweep_file(services, owner, jobID, "sweep")
    if format == "csv":
        return Response(sweep_csv(read_json(path)), media_type=CSV)
    return _json_file(path)


@router.get(
    "/jobs/{jobID}/results/sweep-plot",
    summary="A sweep's plot: maximum run-up against each swept parameter (PNG)",
    response_class=FileResponse,
    responses={200: {"content": {"image/png": {}}}},
)
def sweep_plot(jobID: str, services: ServicesDep, owner: OwnerDep) -> Response:  # noqa: N803
    return FileResponse(_sweep_file(services, owner, jobID, "sweep-plot"), media_type="image/png")
