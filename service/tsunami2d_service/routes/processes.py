"""GET /processes, GET /processes/{processID}, POST /processes/{processID}/execution."""

from __future__ import annotations

import functools
from typing import Annotated, Any

from fastapi import APIRouter, Header, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from ..deps import OwnerDep, ServicesDep
from ..problems import REQUEST_TOO_LARGE, Problem, no_such_process
from ..submission import submit
from ..views import JSON, OGC_REL, PROCESS_ID, base_url, link, status_info

router = APIRouter(tags=["Processes"])

TITLE = "Tsunami2D impulse-tsunami simulation"
DESCRIPTION = (
    "Runs a Tsunami2D scene (discs for water, rock, slides and impactors; quadrilateral "
    "elements for topography and structures): gravity turn-on to equilibrium, then the dynamic "
    "analysis. Outputs what the scene records: run-up, wall forces, gauges, energy budget; "
    "always the physics plan and the HDF5 result file. All numbers are SI (per unit width)."
)

OUTPUTS = {
    "runup": ("Run-up and inundation per shore: maxima and time series (m, s)", JSON),
    "wall-forces": (
        "Wall forces per structure: peaks, times, impulse, moment, design check "
        "(N/m, N*m/m, N*s/m); time series with ?series=true",
        JSON,
    ),
    "gauges": ("Free-surface elevation at the gauges: maxima and time series (m)", JSON),
    "energy": ("Energy budget: kinetic, potential, elastic, dissipated, input (J)", JSON),
    "plan": ("The physics plan (each term on or off, with its reason) and the cost estimate", JSON),
    "hdf5": (
        "The engine's HDF5 result file (H5MD layout, docs/results-format.md)",
        "application/x-hdf5",
    ),
}


@functools.cache
def _scene_schema() -> dict[str, Any]:
    import tsunami2d

    return dict(tsunami2d.Scene.model_json_schema(by_alias=True))


def _summary(request: Request) -> dict[str, Any]:
    import tsunami2d

    return {
        "id": PROCESS_ID,
        "title": TITLE,
        "description": DESCRIPTION,
        "version": tsunami2d.__version__,
        "jobControlOptions": ["async-execute", "dismiss"],
        "outputTransmission": ["reference"],
        "links": [
            link(request, f"/processes/{PROCESS_ID}", "self", "process description"),
            link(
                request,
                f"/processes/{PROCESS_ID}/execution",
                OGC_REL + "execute",
                "execute the process",
            ),
        ],
    }


def _check(process_id: str) -> None:
    if process_id != PROCESS_ID:
        raise no_such_process(process_id)


@router.get("/processes", summary="The processes offered")
def processes(request: Request, _owner: OwnerDep) -> dict[str, Any]:
    return {
        "processes": [_summary(request)],
        "links": [link(request, "/processes", "self", "this document")],
    }


@router.get("/processes/{processID}", summary="Description of a process")
def process(processID: str, request: Request, _owner: OwnerDep) -> dict[str, Any]:  # noqa: N803
    _check(processID)
    doc = _summary(request)
    doc["inputs"] = {
        "scene": {
            "title": "Scene",
            "description": "The analysis: materials, bodies, elements, damping, run control, "
            "disturbances and outputs, in SI or US units (the tsunami2d scene JSON).",
            "minOccurs": 1,
            "maxOccurs": 1,
            "schema": _scene_schema(),
        }
    }
    doc["outputs"] = {
        name: {
            "title": title,
            "schema": {"type": "object"}
            if media == JSON
            else {"type": "string", "contentMediaType": media, "contentEncoding": "binary"},
        }
        for name, (title, media) in OUTPUTS.items()
    }
    return doc


_EXECUTE_BODY = {
    "required": True,
    "content": {
        JSON: {
            "schema": {
                "type": "object",
                "required": ["inputs"],
                "properties": {
                    "inputs": {
                        "type": "object",
                        "required": ["scene"],
                        "properties": {
                            "scene": {
                                "type": "object",
                                "description": "the scene (see the process "
                                "description for its schema)",
                            }
                        },
                    }
                },
            },
            "example": {"inputs": {"scene": {"run": {"duration": 1.0}, "...": "..."}}},
        }
    },
}


async def _read_body(request: Request, limit: int) -> bytes:
    length = request.headers.get("content-length")
    too_large = Problem(
        413,
        "Request too large",
        f"the request body exceeds {limit:,} bytes (TSUNAMI2D_MAX_REQUEST_BYTES)",
        type=REQUEST_TOO_LARGE,
        limit=limit,
    )
    if length is not None and length.isdigit() and int(length) > limit:
        raise too_large
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise too_large
        chunks.append(chunk)
    return b"".join(chunks)


@router.post(
    "/processes/{processID}/execution",
    summary="Execute the process (asynchronously): create a job",
    status_code=201,
    openapi_extra={"requestBody": _EXECUTE_BODY},
    responses={
        201: {"description": "job created; Location names it"},
        200: {"description": "the job created earlier with the same Idempotency-Key and body"},
        409: {"description": "Idempotency-Key reused with another body"},
        413: {"description": "request body too large"},
        422: {"description": "invalid scene (pydantic error locations) or over a limit"},
        429: {"description": "too many unfinished jobs for this client"},
    },
)
async def execute(
    processID: str,  # noqa: N803
    request: Request,
    services: ServicesDep,
    owner: OwnerDep,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key")] = None,
    prefer: Annotated[str | None, Header()] = None,
) -> JSONResponse:
    _check(processID)
    body = await _read_body(request, services.settings.max_request_bytes)
    result = await run_in_threadpool(submit, services, owner, body, idempotency_key)
    job = result.job
    headers = {"Location": f"{base_url(request)}/jobs/{job.id}"}
    if prefer is not None and "respond-async" in prefer:
        headers["Preference-Applied"] = "respond-async"
    if not result.created:
        headers["Idempotent-Replayed"] = "true"
    return JSONResponse(
        status_info(request, job),
        status_code=201 if result.created else 200,
        headers=headers,
        media_type=JSON,
    )
