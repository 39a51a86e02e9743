"""GET /jobs, GET /jobs/{jobID}, DELETE /jobs/{jobID} (dismiss)."""

from __future__ import annotations

import uuid
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request

from ..deps import OwnerDep, ServicesDep
from ..jobs.store import Job
from ..outputs import remove_results
from ..problems import no_such_job
from ..schemas import JobList, StatusInfo, responses
from ..sweep import SWEEP_PROCESS_ID
from ..views import link, status_info

router = APIRouter(tags=["Jobs"])

#: SQLite's INTEGER is 64-bit: a larger OFFSET cannot even be bound (OverflowError).
MAX_OFFSET = 2**63 - 1

Status = Literal["accepted", "running", "successful", "failed", "dismissed"]
ProcessIDs = Annotated[
    list[str] | None, Query(alias="processID", description="only jobs of these processes")
]


def valid_job_id(job_id: str) -> bool:
    """Job ids are canonical UUIDs made by the service; anything else names no job."""
    try:
        return str(uuid.UUID(job_id)) == job_id
    except ValueError:
        return False


def find_job(services: ServicesDep, owner: str, job_id: str) -> Job:
    """The caller's job, or 404 no-such-job (also for someone else's job)."""
    job = services.store.get(job_id, owner) if valid_job_id(job_id) else None
    if job is None:
        raise no_such_job(job_id)
    return job


@router.get(
    "/jobs",
    summary="Your jobs, newest first",
    response_model=None,
    responses=responses(401, 422, 503, ok=JobList),
)
def list_jobs(
    request: Request,
    services: ServicesDep,
    owner: OwnerDep,
    status: Annotated[list[Status] | None, Query(description="only jobs in these states")] = None,
    limit: Annotated[int, Query(ge=1, le=1000, description="1 to 1000")] = 100,
    offset: Annotated[int, Query(ge=0, le=MAX_OFFSET, description="0 to 2**63 - 1")] = 0,
    process_id: ProcessIDs = None,
) -> dict[str, Any]:
    jobs = services.store.list_jobs(owner, status or (), limit, offset, process_id or ())
    return {
        "jobs": [status_info(request, j) for j in jobs],
        "numberReturned": len(jobs),
        "links": [
            link(
                request,
                str(request.url.path) + (f"?{request.url.query}" if request.url.query else ""),
                "self",
                "this list",
            )
        ],
    }


@router.get(
    "/jobs/{jobID}",
    summary="Status of a job",
    response_model=None,
    responses=responses(401, 404, 503, ok=StatusInfo),
)
def get_job(
    jobID: str,
    request: Request,
    services: ServicesDep,  # noqa: N803
    owner: OwnerDep,
) -> dict[str, Any]:
    return status_info(request, find_job(services, owner, jobID))


@router.delete(
    "/jobs/{jobID}",
    summary="Dismiss a job (cancel it, delete its results)",
    response_model=None,
    responses=responses(401, 404, 503, ok=StatusInfo, description="the job, dismissed"),
)
def dismiss_job(
    jobID: str,
    request: Request,
    services: ServicesDep,  # noqa: N803
    owner: OwnerDep,
) -> dict[str, Any]:
    if not valid_job_id(jobID):
        raise no_such_job(jobID)
    got = services.store.dismiss(jobID, owner)
    if got is None:
        raise no_such_job(jobID)
    job, before = got
    if before in ("successful", "failed"):
        remove_results(services.scheduler.job_dir(job.id))
    elif before == "running":
        services.scheduler.wake()  # its worker stops at its next look at the row
    if job.process_id == SWEEP_PROCESS_ID:  # a sweep: dismiss its points with it
        for child_id, child_before in services.store.dismiss_children(job.id):
            if child_before in ("successful", "failed"):
                remove_results(services.scheduler.job_dir(child_id))
        services.scheduler.wake()
    return status_info(request, job)
