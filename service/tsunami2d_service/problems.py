"""Errors as RFC 7807 ``application/problem+json`` documents.

Handlers raise :class:`Problem` (or one of the helpers below); :func:`install` registers the
exception handlers that turn it, FastAPI's request-validation errors, Starlette's HTTP errors
and unexpected exceptions into problem documents. The OGC API - Processes exception types are
used where the standard defines one; the service's own types are relative URIs under
``/problems/`` (listed in docs/service.md).
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

log = logging.getLogger(__name__)

PROBLEM_JSON = "application/problem+json"
OGC = "http://www.opengis.net/def/exceptions/ogcapi-processes-1/1.0/"

NO_SUCH_PROCESS = OGC + "no-such-process"
NO_SUCH_JOB = OGC + "no-such-job"
RESULT_NOT_READY = OGC + "result-not-ready"
JOB_FAILED = "/problems/job-failed"
INVALID_SCENE = "/problems/invalid-scene"
INVALID_REQUEST = "/problems/invalid-request"
SCENE_OVER_LIMIT = "/problems/scene-over-limit"
REQUEST_TOO_LARGE = "/problems/request-too-large"
TOO_MANY_JOBS = "/problems/too-many-jobs"
IDEMPOTENCY_CONFLICT = "/problems/idempotency-key-reused"
UNAUTHORIZED = "/problems/unauthorized"
NO_SUCH_OUTPUT = "/problems/no-such-output"


class Problem(Exception):
    """An error to answer with a problem document: ``type``, ``title``, ``status``, ``detail``
    and any extra members (e.g. ``errors`` for invalid scenes)."""

    def __init__(
        self,
        status: int,
        title: str,
        detail: str | None = None,
        *,
        type: str = "about:blank",
        headers: dict[str, str] | None = None,
        **extra: Any,
    ) -> None:
        super().__init__(detail or title)
        self.status = status
        self.title = title
        self.detail = detail
        self.type = type
        self.headers = headers
        self.extra = extra

    def body(self, instance: str | None = None) -> dict[str, Any]:
        doc: dict[str, Any] = {"type": self.type, "title": self.title, "status": self.status}
        if self.detail:
            doc["detail"] = self.detail
        if instance:
            doc["instance"] = instance
        doc.update(self.extra)
        return doc


def problem_response(problem: Problem, instance: str | None = None) -> JSONResponse:
    return JSONResponse(
        jsonable_encoder(problem.body(instance)),
        status_code=problem.status,
        media_type=PROBLEM_JSON,
        headers=problem.headers,
    )


def no_such_job(job_id: str) -> Problem:
    return Problem(404, "No such job", f"there is no job {job_id!r}", type=NO_SUCH_JOB)


def job_dismissed(job_id: str) -> Problem:
    return Problem(
        404,
        "No such job",
        f"job {job_id} was dismissed; its results were deleted",
        type=NO_SUCH_JOB,
        jobStatus="dismissed",
    )


def no_such_process(process_id: str) -> Problem:
    return Problem(
        404,
        "No such process",
        f"there is no process {process_id!r}; this service offers 'tsunami2d' and "
        "'tsunami2d-sweep'",
        type=NO_SUCH_PROCESS,
    )


def result_not_ready(job_id: str, status: str) -> Problem:
    return Problem(
        404,
        "Result not ready",
        f"job {job_id} is {status}; results exist once it is successful",
        type=RESULT_NOT_READY,
        jobStatus=status,
    )


def validation_errors(errors: list[Any], prefix: tuple[str | int, ...] = ()) -> list[Any]:
    """pydantic errors as JSON: location (with ``prefix``), message and type of each."""
    out = []
    for e in errors:
        item = {"loc": [*prefix, *e["loc"]], "msg": e["msg"], "type": e["type"]}
        if "input" in e and isinstance(e["input"], (str, int, float, bool)):
            item["input"] = e["input"]
        out.append(item)
    return out


_STATUS_TITLES = {
    400: "Bad request",
    401: "Unauthorized",
    403: "Forbidden",
    404: "Not found",
    405: "Method not allowed",
    406: "Not acceptable",
    409: "Conflict",
    413: "Content too large",
    415: "Unsupported media type",
    422: "Unprocessable content",
    429: "Too many requests",
    500: "Internal server error",
    503: "Service unavailable",
}


def install(app: FastAPI) -> None:
    """Register the handlers that answer every error with a problem document."""

    async def on_problem(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, Problem)
        return problem_response(exc, request.url.path)

    async def on_http(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, StarletteHTTPException)
        title = _STATUS_TITLES.get(exc.status_code, "Error")
        detail = exc.detail if isinstance(exc.detail, str) and exc.detail != title else None
        headers = dict(exc.headers) if exc.headers else None
        return problem_response(
            Problem(exc.status_code, title, detail, headers=headers), request.url.path
        )

    async def on_validation(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        return problem_response(
            Problem(
                422,
                "Invalid request",
                "the request's parameters are not valid",
                type=INVALID_REQUEST,
                errors=validation_errors(list(exc.errors())),
            ),
            request.url.path,
        )

    async def on_error(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return problem_response(
            Problem(500, "Internal server error", "the service hit an unexpected error"),
            request.url.path,
        )

    app.add_exception_handler(Problem, on_problem)
    app.add_exception_handler(StarletteHTTPException, on_http)
    app.add_exception_handler(RequestValidationError, on_validation)
    app.add_exception_handler(Exception, on_error)
