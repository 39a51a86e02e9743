"""GET /processes, GET /processes/{processID}, POST /processes/{processID}/execution."""

from __future__ import annotations

import functools
from typing import Annotated, Any

from fastapi import APIRouter, Header, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from ..deps import OwnerDep, ServicesDep
from ..problems import REQUEST_TOO_LARGE, UNSUPPORTED_MEDIA_TYPE, Problem, no_such_process
from ..schemas import ProcessDescription, ProcessList, StatusInfo, responses
from ..submission import submit
from ..sweep import SWEEP_OUTPUTS, SWEEP_PROCESS_ID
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
    "energy": ("Energy budget: kinetic, potential, elastic, dissipated, input, removed (J)", JSON),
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


SWEEP_TITLE = "Tsunami2D parameter sweep"
SWEEP_DESCRIPTION = (
    "Runs a base scene at every point of a parameter grid (dotted paths into the scene, each "
    "with a list of values or a range {start, stop, num|step}; the Cartesian product): one "
    "child job of the process 'tsunami2d' per point, and a summary table of every point's "
    "parameters with its maximum run-up and inundation per shore and peak wall forces (JSON, "
    "CSV) and a plot of run-up against each swept parameter."
)
SWEEP_OUTPUT_TITLES = {
    "sweep": (
        "Table of every point: parameters, status, job, max run-up and inundation (m), "
        "peak wall forces (N/m); ?format=csv for CSV",
        JSON,
    ),
    "sweep-plot": ("Maximum run-up against each swept parameter", "image/png"),
}
assert set(SWEEP_OUTPUT_TITLES) == set(SWEEP_OUTPUTS)

GRID_SCHEMA: dict[str, Any] = {
    "type": "object",
    "minProperties": 1,
    "description": "dotted path into the scene (with its defaults filled in; list items by "
    "index or name, e.g. bodies.rock.fill.radius) -> values",
    "additionalProperties": {
        "oneOf": [
            {"type": "array", "minItems": 1},
            {
                "type": "object",
                "required": ["start", "stop"],
                "properties": {
                    "start": {"type": "number"},
                    "stop": {"type": "number"},
                    "num": {"type": "integer", "minimum": 1},
                    "step": {"type": "number", "exclusiveMinimum": 0},
                },
                "additionalProperties": False,
            },
        ]
    },
    "example": {
        "run.duration": [1.0, 2.0],
        "materials.water.density": {"start": 950, "stop": 1050, "num": 3},
    },
}


def _summary(request: Request, process_id: str = PROCESS_ID) -> dict[str, Any]:
    import tsunami2d

    sweep = process_id == SWEEP_PROCESS_ID
    return {
        "id": process_id,
        "title": SWEEP_TITLE if sweep else TITLE,
        "description": SWEEP_DESCRIPTION if sweep else DESCRIPTION,
        "version": tsunami2d.__version__,
        "jobControlOptions": ["async-execute", "dismiss"],
        "outputTransmission": ["reference"],
        "links": [
            link(request, f"/processes/{process_id}", "self", "process description"),
            link(
                request,
                f"/processes/{process_id}/execution",
                OGC_REL + "execute",
                "execute the process",
            ),
        ],
    }


def _check(process_id: str) -> None:
    if process_id not in (PROCESS_ID, SWEEP_PROCESS_ID):
        raise no_such_process(process_id)


@router.get(
    "/processes",
    summary="The processes offered",
    response_model=None,
    responses=responses(401, ok=ProcessList),
)
def processes(request: Request, _owner: OwnerDep) -> dict[str, Any]:
    return {
        "processes": [_summary(request), _summary(request, SWEEP_PROCESS_ID)],
        "links": [link(request, "/processes", "self", "this document")],
    }


def _output_doc(title: str, media: str) -> dict[str, Any]:
    return {
        "title": title,
        "schema": {"type": "object"}
        if media == JSON
        else {"type": "string", "contentMediaType": media, "contentEncoding": "binary"},
    }


@router.get(
    "/processes/{processID}",
    summary="Description of a process",
    response_model=None,
    responses=responses(401, 404, ok=ProcessDescription),
)
def process(processID: str, request: Request, _owner: OwnerDep) -> dict[str, Any]:  # noqa: N803
    _check(processID)
    doc = _summary(request, processID)
    if processID == SWEEP_PROCESS_ID:
        doc["inputs"] = {
            "scene": {
                "title": "Base scene",
                "description": "The scene every point starts from (the tsunami2d scene JSON).",
                "minOccurs": 1,
                "maxOccurs": 1,
                "schema": _scene_schema(),
            },
            "grid": {
                "title": "Parameter grid",
                "description": "Dotted paths into the scene and the values to try; the sweep "
                "is their Cartesian product.",
                "minOccurs": 1,
                "maxOccurs": 1,
                "schema": GRID_SCHEMA,
            },
        }
        doc["outputs"] = {n: _output_doc(t, m) for n, (t, m) in SWEEP_OUTPUT_TITLES.items()}
        return doc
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


def _check_content_type(request: Request) -> None:
    """415 unless the body is declared JSON. Not a formality: a browser sends text/plain,
    form and untyped bodies cross-origin without a CORS preflight, so accepting them would
    let any web page create jobs from a visitor's browser when auth is off."""
    declared = request.headers.get("content-type")
    media = (declared or "").split(";", 1)[0].strip().lower()
    if media != JSON:
        got = f"Content-Type is {declared!r}" if declared else "the request has no Content-Type"
        raise Problem(
            415,
            "Unsupported media type",
            f"{got}; send the body as JSON with Content-Type: application/json",
            type=UNSUPPORTED_MEDIA_TYPE,
            headers={"Accept-Post": JSON},
        )


def client_address(request: Request) -> str:
    """The peer address (a proxy in front makes it the proxy's)."""
    return request.client.host if request.client is not None else "unknown"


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
    response_model=None,
    responses=responses(
        400,
        401,
        404,
        408,
        409,
        413,
        415,
        422,
        429,
        503,
        ok=StatusInfo,
        status=201,
        description="job created; Location names it",
        headers=("Location", "Preference-Applied"),
        extra={
            200: {
                "description": "the job created earlier with the same Idempotency-Key and body",
                "content": {JSON: {"schema": {"$ref": "#/components/schemas/StatusInfo"}}},
                "header_names": ("Location", "Idempotent-Replayed", "Preference-Applied"),
            }
        },
    ),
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
    _check_content_type(request)
    body = await _read_body(request, services.settings.max_request_bytes)
    # Without keys every client is the one owner 'anonymous'; the queue quota then counts
    # per address, so that one client cannot fill the queue for all.
    client = None if services.settings.auth_enabled else client_address(request)
    result = await run_in_threadpool(
        submit, services, owner, body, idempotency_key, processID, client
    )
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
