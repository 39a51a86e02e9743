"""GET / (landing), GET /conformance, GET /health."""

from __future__ import annotations

import time
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from .. import __version__
from ..deps import DetailsDep, OwnerDep, ServicesDep
from ..schemas import Conformance, Health, Landing, responses
from ..views import JSON, OGC_REL, link

router = APIRouter()

#: Not ``.../conf/oas30``: that class is for an OpenAPI 3.0 definition, and this service's
#: document is OpenAPI 3.1 (FastAPI's); OGC API - Processes 1.0 has no 3.1 class
#: (docs/service.md, "The OpenAPI document").
CONFORMANCE = [
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/core",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/ogc-process-description",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/json",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/job-list",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/dismiss",
]


@router.get(
    "/",
    tags=["Capabilities"],
    summary="Landing page (open)",
    response_model=None,
    responses=responses(ok=Landing),
)
def landing(request: Request) -> dict[str, Any]:
    return {
        "title": "Tsunami2D job service",
        "description": "Discrete-element simulations of impulse tsunamis (OGC API - Processes "
        "1.0): submit a scene to the process 'tsunami2d', follow its job, fetch run-up, wall "
        "forces, gauges, energy, the plan and the HDF5 result.",
        "links": [
            link(request, "/", "self", "this document"),
            link(
                request,
                "/openapi.json",
                "service-desc",
                "the API definition",
                "application/vnd.oai.openapi+json;version=3.1",
            ),
            link(request, "/docs", "service-doc", "the API documentation", "text/html"),
            link(request, "/conformance", OGC_REL + "conformance", "conformance classes"),
            link(request, "/processes", OGC_REL + "processes", "the processes"),
            link(request, "/jobs", OGC_REL + "job-list", "your jobs"),
            link(request, "/health", "status", "health of the service"),
        ],
    }


@router.get(
    "/conformance",
    tags=["Capabilities"],
    summary="Conformance classes",
    response_model=None,
    responses=responses(401, ok=Conformance),
)
def conformance(_owner: OwnerDep) -> dict[str, Any]:
    return {"conformsTo": CONFORMANCE}


_HEALTH_RESPONSES = responses(503, ok=Health, description="all workers are up")
# 503 is also the health document itself, when not all workers are up.
_HEALTH_RESPONSES[503]["description"] = (
    "workers not (all) alive (the health document), or the service is starting or stopping "
    "(a problem)"
)
_HEALTH_RESPONSES[503]["content"][JSON] = _HEALTH_RESPONSES[200]["content"][JSON]


@router.get(
    "/health",
    tags=["Capabilities"],
    summary="Health (open)",
    response_model=None,
    responses=_HEALTH_RESPONSES,
)
def health(services: ServicesDep, details: DetailsDep) -> JSONResponse:
    s = services
    counts = s.store.counts()
    info = getattr(s.executor, "health", None)
    workers: dict[str, Any] = (
        dict(info())
        if callable(info)
        else {"configured": s.scheduler.capacity, "alive": s.scheduler.capacity}
    )
    workers["active_jobs"] = s.scheduler.active()
    alive = int(workers.get("alive", 0))
    configured = int(workers.get("configured", s.settings.workers))
    status = (
        "ok" if alive >= configured else ("starting" if workers.get("starting") else "degraded")
    )
    import tsunami2d

    if not details:  # open for liveness probes; every user's counts and the PIDs need a key
        body_open = {
            "status": status,
            "service_version": __version__,
            "details": "send Authorization: Bearer <API key> for workers, queue and jobs",
        }
        return JSONResponse(body_open, status_code=200 if status == "ok" else 503, media_type=JSON)
    body = {
        "status": status,
        "service_version": __version__,
        "engine_version": tsunami2d.__version__,
        "workers": {k: v for k, v in workers.items() if k != "processes"},
        "worker_processes": workers.get("processes", []),
        "queue": {"length": counts["accepted"], "running": counts["running"]},
        "jobs": counts,
        "numba": {
            "threads_per_worker": workers.get("numba_threads", s.settings.threads_per_worker),
            "threading_layer": workers.get("threading_layer"),
        },
        "database": {"journal_mode": s.store.journal_mode()},
        "recovered_at_start": s.scheduler.recovered,
        "retention": None if s.scheduler.retention is None else s.scheduler.retention.as_dict(),
        "uptime_seconds": round(time.time() - s.scheduler.started_at, 1),
    }
    return JSONResponse(body, status_code=200 if status == "ok" else 503, media_type=JSON)
