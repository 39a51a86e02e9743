"""Errors as RFC 7807 ``application/problem+json`` documents.

Handlers raise :class:`Problem` (or one of the helpers below); :func:`install` registers the
exception handlers that turn it, FastAPI's request-validation errors and Starlette's HTTP
errors into problem documents (unexpected exceptions: :mod:`.middleware`). The OGC API -
Processes exception types are used where the standard defines one; the service's own types
are relative URIs under ``/problems/`` (listed in docs/service.md).
"""

from __future__ import annotations

import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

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
RESULT_DAMAGED = "/problems/result-damaged"
UNSUPPORTED_MEDIA_TYPE = "/problems/unsupported-media-type"
INTERNAL_ERROR = "/problems/internal-error"
REQUEST_TIMEOUT = "/problems/request-timeout"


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


def where(loc: list[Any] | tuple[Any, ...]) -> str:
    """A location as one dotted path: ``inputs.scene.bodies[0].fill.radius``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "the body"


def too_many_jobs(count: int, limit: int, client: str | None, what: str = "jobs") -> Problem:
    """429: the client already has ``limit`` unfinished jobs; ``client`` is the address the
    quota counts by (auth off), else None (the API key's owner)."""
    who = "you have" if client is None else f"your address {client} has"
    return Problem(
        429,
        "Too many unfinished jobs",
        f"{who} {count} unfinished {what} (accepted or running); this service allows "
        f"{limit} per client (TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT); wait for some to finish "
        "or dismiss them",
        type=TOO_MANY_JOBS,
        headers={"Retry-After": "30"},
    )


def result_damaged(job_id: str, output: str, why: str) -> Problem:
    return Problem(
        500,
        "Result damaged",
        f"the stored {output!r} output of job {job_id} is damaged ({why}); "
        "submit the scene again to recompute it",
        type=RESULT_DAMAGED,
        jobID=job_id,
        output=output,
    )


def validation_errors(errors: list[Any], prefix: tuple[str | int, ...] = ()) -> list[Any]:
    """pydantic errors as JSON: location (with ``prefix``), message and type of each."""
    out = []
    for e in errors:
        item = {"loc": [*prefix, *e["loc"]], "msg": e["msg"], "type": e["type"]}
        value = e.get("input")
        # A non-finite float cannot be encoded in JSON: leave it out rather than fail.
        if isinstance(value, (str, int, float, bool)) and not (
            isinstance(value, float) and not math.isfinite(value)
        ):
            item["input"] = value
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


def errors_detail(errors: list[dict[str, Any]]) -> str:
    """One line naming the first invalid field or parameter and what it should be."""
    if not errors:
        return "the request is not valid"
    first = errors[0]
    loc = list(first["loc"])
    kind = loc.pop(0) if loc and loc[0] in ("query", "path", "header", "body") else None
    name = where(loc) if loc else "the request"
    more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
    return f"{kind + ' parameter ' if kind else ''}{name}: {first['msg']}{more}"


def request_id(request: Request) -> str | None:
    value = request.scope.get("state", {}).get("request_id")
    return str(value) if value is not None else None


def internal_error(rid: str | None) -> Problem:
    ref = f"; quote request id {rid} when reporting it" if rid else ""
    extra: dict[str, Any] = {"requestID": rid} if rid else {}
    return Problem(
        500,
        "Internal server error",
        f"the service hit an unexpected error{ref}",
        type=INTERNAL_ERROR,
        **extra,
    )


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
        errors = validation_errors(list(exc.errors()))
        return problem_response(
            Problem(
                422,
                "Invalid request",
                errors_detail(errors),
                type=INVALID_REQUEST,
                errors=errors,
            ),
            request.url.path,
        )

    async def on_error(request: Request, exc: Exception) -> JSONResponse:
        # A backstop: .middleware answers (and logs) unexpected errors and re-raises only
        # when half a response is out, which this answer cannot follow either.
        return problem_response(internal_error(request_id(request)), request.url.path)

    app.add_exception_handler(Problem, on_problem)
    app.add_exception_handler(StarletteHTTPException, on_http)
    app.add_exception_handler(RequestValidationError, on_validation)
    app.add_exception_handler(Exception, on_error)
