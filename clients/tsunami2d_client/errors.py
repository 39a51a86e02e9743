"""The exceptions of the client, keyed to the service's HTTP status and problem type.

::

    Tsunami2DError
    ├── APIError                 an HTTP error answer (problem+json); status_code, problem, ...
    │   ├── BadRequest           400  body not JSON, bad Idempotency-Key
    │   ├── Unauthorized         401/403  no or unknown API key
    │   ├── NotFound             404  no such job / process / output
    │   │   └── ResultNotReady   404  results of an accepted or running job
    │   ├── Conflict             409  Idempotency-Key reused with another body
    │   ├── RequestTooLarge      413
    │   ├── ValidationFailed     422  invalid scene (``errors``: field locations), over a limit
    │   ├── RateLimited          429  too many unfinished jobs (``retry_after``)
    │   └── ServerError          5xx
    ├── JobFailed                the job failed; ``diagnosis`` is the engine's report
    ├── JobDismissed             the job was dismissed (cancelled) while waited for
    ├── Timeout                  a request, or job.wait(timeout=...), took too long
    └── ConnectionFailed         the service could not be reached
"""

from __future__ import annotations

import email.utils
import time
from dataclasses import dataclass
from typing import Any

import httpx

__all__ = [
    "APIError",
    "BadRequest",
    "Conflict",
    "ConnectionFailed",
    "FieldError",
    "JobDismissed",
    "JobFailed",
    "NotFound",
    "RateLimited",
    "RequestTooLarge",
    "ResultNotReady",
    "ServerError",
    "Timeout",
    "Tsunami2DError",
    "Unauthorized",
    "ValidationFailed",
    "ValidationSkipped",
    "error_from_response",
    "retry_after_seconds",
]

JOB_FAILED = "/problems/job-failed"
RESULT_NOT_READY = "/result-not-ready"


class Tsunami2DError(Exception):
    """Base class of every error the client raises."""


class ValidationSkipped(UserWarning):
    """Warned (once) when a scene is sent without local validation because the engine
    package ``tsunami2d`` is not importable; the service still validates it."""


@dataclass(frozen=True)
class FieldError:
    """One problem of an invalid scene: ``loc`` as the service reports it, e.g.
    ``("inputs", "scene", "bodies", 0, "material")``, the message and the pydantic error type."""

    loc: tuple[str | int, ...]
    msg: str
    type: str

    @property
    def scene_loc(self) -> tuple[str | int, ...]:
        """The location inside the scene (``("bodies", 0, "material")``)."""
        if self.loc[:2] == ("inputs", "scene"):
            return self.loc[2:]
        return self.loc

    def __str__(self) -> str:
        return f"{'.'.join(str(p) for p in self.scene_loc) or '(scene)'}: {self.msg}"


class APIError(Tsunami2DError):
    """An error answer of the service. ``problem`` is its RFC 7807 document (``type``,
    ``title``, ``status``, ``detail`` and more members); ``response`` the HTTP response (None
    for an error found before sending, i.e. a local validation failure)."""

    def __init__(
        self,
        status_code: int,
        problem: dict[str, Any],
        response: httpx.Response | None = None,
    ) -> None:
        self.status_code = status_code
        self.problem = problem
        self.response = response
        self.type: str = str(problem.get("type", "about:blank"))
        self.title: str = str(problem.get("title", httpx.codes.get_reason_phrase(status_code)))
        self.detail: str | None = problem.get("detail")
        super().__init__(self._message())

    def _message(self) -> str:
        text = f"{self.status_code} {self.title}"
        return f"{text}: {self.detail}" if self.detail else text


class BadRequest(APIError):
    """400: the request itself is malformed."""


class Unauthorized(APIError):
    """401 (or 403): the service needs an API key (``api_key=`` / ``TSUNAMI2D_API_KEY``) and
    none, or an unknown one, was sent."""


class NotFound(APIError):
    """404: no such job (also someone else's job, or a dismissed one), process or output."""

    @property
    def job_status(self) -> str | None:
        """``jobStatus`` of the problem, e.g. ``"dismissed"``, when the service gives it."""
        value = self.problem.get("jobStatus")
        return None if value is None else str(value)


class ResultNotReady(NotFound):
    """404 result-not-ready: the job is still ``accepted`` or ``running`` (see ``job_status``)."""


class Conflict(APIError):
    """409: the Idempotency-Key was used before with another body; ``job_id`` names that job."""

    @property
    def job_id(self) -> str | None:
        value = self.problem.get("jobID")
        return None if value is None else str(value)


class RequestTooLarge(APIError):
    """413: the request body exceeds the service's limit."""


class ValidationFailed(APIError):
    """422: the scene (or the request) is not valid. ``errors`` lists each problem with its
    field location; ``limit`` is ``{"name", "value", "maximum"}`` for a scene over a limit.

    Raised with the same content whether the scene was checked locally (with the engine's
    schema, before anything is sent: ``local`` is True, ``response`` None) or by the service."""

    def __init__(
        self,
        status_code: int,
        problem: dict[str, Any],
        response: httpx.Response | None = None,
        *,
        local: bool = False,
    ) -> None:
        self.errors = [
            FieldError(
                tuple(e.get("loc", ())), str(e.get("msg", "")), str(e.get("type", "value_error"))
            )
            for e in problem.get("errors") or []
            if isinstance(e, dict)
        ]
        self.limit: dict[str, Any] | None = problem.get("limit")
        self.local = local
        super().__init__(status_code, problem, response)

    @property
    def locations(self) -> list[tuple[str | int, ...]]:
        """Each problem's location as the service reports it: ``("inputs", "scene", ...)``."""
        return [e.loc for e in self.errors]

    def _message(self) -> str:
        lines = [super()._message(), *(f"  {e}" for e in self.errors)]
        return "\n".join(lines)


class RateLimited(APIError):
    """429: too many unfinished jobs for this client; ``retry_after`` in seconds (or None)."""

    @property
    def retry_after(self) -> float | None:
        return None if self.response is None else retry_after_seconds(self.response.headers)


class ServerError(APIError):
    """5xx: the service failed (or is starting or stopping: 503)."""


class JobFailed(Tsunami2DError):
    """The job failed. ``diagnosis`` is the engine's report (for a numerical instability: the
    quantity, value, limit, time, step, zones, time step and the suggested ``fix``); ``problem``
    the whole problem document (the job's ``exception``)."""

    def __init__(self, job_id: str, problem: dict[str, Any], status_code: int | None = None):
        self.job_id = job_id
        self.problem = problem
        self.status_code = status_code
        self.title = str(problem.get("title", "Job failed"))
        self.detail: str | None = problem.get("detail")
        diagnosis = problem.get("diagnosis")
        self.diagnosis: dict[str, Any] | None = diagnosis if isinstance(diagnosis, dict) else None
        text = f"job {job_id} failed: {self.title}"
        if self.detail:
            text += f": {self.detail}"
        if self.diagnosis and self.diagnosis.get("fix"):
            text += f" (fix: {self.diagnosis['fix']})"
        super().__init__(text)


class JobDismissed(Tsunami2DError):
    """The job was dismissed (cancelled, its results deleted) before it finished."""

    def __init__(self, job_id: str) -> None:
        self.job_id = job_id
        super().__init__(f"job {job_id} was dismissed")


class Timeout(Tsunami2DError):
    """A request got no answer in time (after its retries), or ``job.wait(timeout=...)``
    ran out; ``job_id`` is set in the latter case (the job goes on running)."""

    def __init__(self, message: str, job_id: str | None = None) -> None:
        self.job_id = job_id
        super().__init__(message)


class ConnectionFailed(Tsunami2DError):
    """The service could not be reached (after the retries)."""


class DigestMismatch(Tsunami2DError):
    """A response (a download) did not match the SHA-256 its ``Digest`` header announced,
    after the retries; a download's partial file is removed."""


_BY_STATUS: dict[int, type[APIError]] = {
    400: BadRequest,
    401: Unauthorized,
    403: Unauthorized,
    404: NotFound,
    409: Conflict,
    413: RequestTooLarge,
    422: ValidationFailed,
    429: RateLimited,
}


def _problem_of(response: httpx.Response) -> dict[str, Any]:
    try:
        doc = response.json()
    except ValueError:
        doc = None
    if isinstance(doc, dict):
        return doc
    text = response.text.strip()
    return {"title": response.reason_phrase or "Error", "detail": text[:500] or None}


def error_from_response(response: httpx.Response) -> Tsunami2DError:
    """The exception for an error response (status >= 400)."""
    status = response.status_code
    problem = _problem_of(response)
    kind = str(problem.get("type", ""))
    if kind.endswith(JOB_FAILED):
        return JobFailed(str(problem.get("jobID", "?")), problem, status)
    if status == 404 and kind.endswith(RESULT_NOT_READY):
        return ResultNotReady(status, problem, response)
    cls = _BY_STATUS.get(status, ServerError if status >= 500 else APIError)
    return cls(status, problem, response)


def retry_after_seconds(headers: httpx.Headers) -> float | None:
    """``Retry-After`` in seconds (delta-seconds or an HTTP date), None if absent or invalid."""
    value = headers.get("retry-after")
    if value is None:
        return None
    try:
        seconds = float(value)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(value)
        except (TypeError, ValueError):
            return None
        seconds = when.timestamp() - time.time()
    return max(0.0, seconds) if seconds == seconds else None
