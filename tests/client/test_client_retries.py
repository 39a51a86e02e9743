"""Retries, backoff, Retry-After, Idempotency-Key and the mapping of every error status, with
``httpx.MockTransport``; each test runs with Client and with AsyncClient (``mode``)."""

from __future__ import annotations

import email.utils
import time
import uuid
from collections.abc import Awaitable, Callable
from typing import Any

import httpx
import pytest
from client_helpers import Mode
from svc_helpers import BOX

import tsunami2d_client as t2c

pytestmark = pytest.mark.anyio

JOB = "8c0e8a3e-2f4b-4e0a-9a57-1f1b8f6a9d10"
PROBLEM = {"content-type": "application/problem+json"}


def info(status: str = "running", progress: int = 40, **more: Any) -> dict[str, Any]:
    return {"jobID": JOB, "status": status, "progress": progress, "message": "t = 1 s", **more}


Step = Callable[[], httpx.Response] | Exception


def answer(status: int, doc: Any = None, **headers: str) -> Callable[[], httpx.Response]:
    """A fresh response per request (a response object cannot be sent twice)."""
    return lambda: httpx.Response(status, json=doc, headers=headers)


class Script:
    """A MockTransport handler: answers (or raises) the given steps in order, the last one
    for every further request; records the requests."""

    def __init__(self, *steps: Step) -> None:
        self.steps = list(steps)
        self.requests: list[httpx.Request] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        step = self.steps.pop(0) if len(self.steps) > 1 else self.steps[0]
        if isinstance(step, Exception):
            raise step
        return step()


async def drive(
    mode: Mode, script: Script, use: Callable[[Any], Awaitable[Any]], **options: Any
) -> Any:
    """``use(client)`` with a client answered by ``script``."""
    client = mode.client(handler=script, **options)
    try:
        return await use(client)
    finally:
        await mode.close(client)


async def get(mode: Mode, script: Script, job_id: str = JOB, **options: Any) -> Any:
    return await drive(mode, script, lambda c: mode(c.jobs.get, job_id), **options)


async def submit(mode: Mode, script: Script, **kwargs: Any) -> Any:
    return await drive(mode, script, lambda c: mode(c.submit, BOX, **kwargs))


async def wait(mode: Mode, script: Script, **kwargs: Any) -> Any:
    async def use(client: Any) -> Any:
        job = await mode(client.jobs.get, JOB)
        return await mode(job.wait, **kwargs)

    return await drive(mode, script, use)


async def test_429_then_200_waits_the_retry_after(mode: Mode, sleeps: list[float]) -> None:
    script = Script(answer(429, {"title": "Too many"}, **{"Retry-After": "1"}), answer(200, info()))
    job = await get(mode, script)
    assert job.id == JOB and job.status == "running" and job.progress == 40
    assert len(script.requests) == 2
    assert sleeps == [1.0]


async def test_503_with_retry_after_and_without(mode: Mode, sleeps: list[float]) -> None:
    script = Script(
        answer(503, None, **{"Retry-After": "2"}),
        answer(503),  # no Retry-After: exponential backoff with jitter
        answer(200, info()),
    )
    await get(mode, script)
    assert len(script.requests) == 3
    assert sleeps[0] == 2.0
    assert 0.75 <= sleeps[1] <= 1.0  # backoff(1) = 1 s less up to 25 % jitter


async def test_retry_after_as_http_date(mode: Mode, sleeps: list[float]) -> None:
    when = email.utils.formatdate(time.time() + 5, usegmt=True)
    await get(mode, Script(answer(503, None, **{"Retry-After": when}), answer(200, info())))
    assert 3.5 <= sleeps[0] <= 5.0


async def test_backoff_grows_and_retries_run_out(mode: Mode, sleeps: list[float]) -> None:
    script = Script(answer(502, {"title": "Bad gateway"}))
    with pytest.raises(t2c.ServerError) as err:
        await get(mode, script)
    assert err.value.status_code == 502
    assert len(script.requests) == 3  # max_retries=2: three tries in all
    assert len(sleeps) == 2
    assert 0.375 <= sleeps[0] <= 0.5 and 0.75 <= sleeps[1] <= 1.0


async def test_retry_after_beyond_the_cap_is_not_waited_for(
    mode: Mode, sleeps: list[float]
) -> None:
    script = Script(answer(429, {"title": "Too many"}, **{"Retry-After": "120"}))
    with pytest.raises(t2c.RateLimited) as err:
        await get(mode, script)
    assert err.value.retry_after == 120.0
    assert len(script.requests) == 1 and sleeps == []


async def test_max_retries_zero(mode: Mode, sleeps: list[float]) -> None:
    script = Script(answer(503), answer(200, info()))
    with pytest.raises(t2c.ServerError):
        await get(mode, script, max_retries=0)
    assert len(script.requests) == 1 and sleeps == []


async def test_connection_error_is_retried(mode: Mode, sleeps: list[float]) -> None:
    script = Script(httpx.ConnectError("connection refused"), answer(200, info()))
    assert (await get(mode, script)).status == "running"
    assert len(script.requests) == 2 and len(sleeps) == 1


async def test_connection_errors_and_timeouts_after_the_retries(
    mode: Mode, sleeps: list[float]
) -> None:
    with pytest.raises(t2c.ConnectionFailed, match="TSUNAMI2D_URL"):
        await get(mode, Script(httpx.ConnectError("connection refused")))
    script = Script(httpx.ReadTimeout("slow"))
    with pytest.raises(t2c.Timeout):
        await get(mode, script)
    assert len(script.requests) == 3
    with pytest.raises(t2c.ConnectionFailed, match="RemoteProtocolError"):
        await get(mode, Script(httpx.RemoteProtocolError("peer closed")))


async def test_post_is_retried_with_the_same_idempotency_key(
    mode: Mode, sleeps: list[float]
) -> None:
    script = Script(
        httpx.ReadTimeout("answer lost"),  # sent, answer lost: only the key makes this safe
        answer(503),
        answer(201, info("accepted", 0)),
    )
    job = await submit(mode, script)
    assert job.status == "accepted"
    keys = [r.headers["idempotency-key"] for r in script.requests]
    assert len(keys) == 3 and len(set(keys)) == 1
    assert uuid.UUID(keys[0]).version == 4
    assert [r.content for r in script.requests] == [script.requests[0].content] * 3
    assert script.requests[0].headers["prefer"] == "respond-async"
    # a new submission gets a new key
    again = Script(answer(201, info("accepted", 0)))
    await submit(mode, again)
    assert again.requests[0].headers["idempotency-key"] != keys[0]


async def test_own_idempotency_key_is_sent(mode: Mode, sleeps: list[float]) -> None:
    script = Script(answer(503), answer(200, info("accepted", 0)))
    await submit(mode, script, idempotency_key="rockfall-1")
    assert [r.headers["idempotency-key"] for r in script.requests] == ["rockfall-1"] * 2


async def test_post_without_key_is_not_retried(mode: Mode, sleeps: list[float]) -> None:
    failed = Script(answer(500, {"title": "Internal server error"}), answer(201, info()))
    with pytest.raises(t2c.ServerError):
        await submit(mode, failed, idempotency_key=False)
    assert len(failed.requests) == 1 and "idempotency-key" not in failed.requests[0].headers
    for step in (answer(503), answer(429), httpx.ReadTimeout("answer lost")):
        script = Script(step, answer(201, info()))
        with pytest.raises((t2c.ServerError, t2c.RateLimited, t2c.Timeout)):
            await submit(mode, script, idempotency_key=False)
        assert len(script.requests) == 1
    # ... except when it never left: a refused connection
    refused = Script(httpx.ConnectError("refused"), answer(201, info("accepted", 0)))
    assert (await submit(mode, refused, idempotency_key=False)).status == "accepted"
    assert len(refused.requests) == 2
    assert sleeps  # backoff before that retry


async def test_500_is_not_retried_even_for_get(mode: Mode, sleeps: list[float]) -> None:
    script = Script(answer(500, {"title": "Internal server error"}))
    with pytest.raises(t2c.ServerError):
        await get(mode, script)
    assert len(script.requests) == 1


def problem(status: int, type: str = "about:blank", **more: Any) -> dict[str, Any]:
    return {"type": type, "title": f"title {status}", "status": status, "detail": "why", **more}


OGC = "http://www.opengis.net/def/exceptions/ogcapi-processes-1/1.0/"
ERRORS = [
    (400, problem(400, "/problems/invalid-request"), t2c.BadRequest),
    (401, problem(401, "/problems/unauthorized"), t2c.Unauthorized),
    (403, problem(403), t2c.Unauthorized),
    (404, problem(404, OGC + "no-such-job"), t2c.NotFound),
    (404, problem(404, OGC + "result-not-ready", jobStatus="running"), t2c.ResultNotReady),
    (409, problem(409, "/problems/idempotency-key-reused", jobID=JOB), t2c.Conflict),
    (413, problem(413, "/problems/request-too-large", limit=10), t2c.RequestTooLarge),
    (422, problem(422, "/problems/invalid-scene", errors=[]), t2c.ValidationFailed),
    (429, problem(429, "/problems/too-many-jobs"), t2c.RateLimited),
    (418, problem(418), t2c.APIError),
    (500, problem(500), t2c.ServerError),
    (500, problem(500, "/problems/job-failed", jobID=JOB, diagnosis={"fix": "smaller dt"}),
     t2c.JobFailed),
    (502, None, t2c.ServerError),
    (503, problem(503), t2c.ServerError),
    (504, problem(504), t2c.ServerError),
]  # fmt: skip


@pytest.mark.parametrize(
    ("status", "doc", "kind"), ERRORS, ids=[f"{s}-{k.__name__}" for s, _, k in ERRORS]
)
async def test_each_status_maps_to_its_exception(
    mode: Mode, sleeps: list[float], status: int, doc: Any, kind: type[Exception]
) -> None:
    with pytest.raises(kind) as err:
        await get(mode, Script(answer(status, doc, **PROBLEM)), max_retries=0)
    exc = err.value
    assert isinstance(exc, t2c.Tsunami2DError)
    assert type(exc) is kind  # the most specific class, not merely a base
    assert getattr(exc, "status_code", None) == status
    if doc is not None:
        assert exc.problem == doc  # type: ignore[attr-defined]
        assert "why" in str(exc)
    if kind is t2c.ResultNotReady:
        assert isinstance(exc, t2c.NotFound) and exc.job_status == "running"
    if kind is t2c.Conflict:
        assert exc.job_id == JOB  # type: ignore[attr-defined]
    if kind is t2c.JobFailed:
        assert exc.job_id == JOB and exc.diagnosis == {"fix": "smaller dt"}  # type: ignore[attr-defined]
        assert "smaller dt" in str(exc)
    if kind is not t2c.JobFailed:
        assert isinstance(exc, t2c.APIError) and exc.response is not None


async def test_validation_failed_carries_the_field_locations(mode: Mode) -> None:
    errors = [
        {"loc": ["inputs", "scene", "bodies", 0, "material"], "msg": "unknown material 'x'",
         "type": "scene_check"},
        {"loc": ["inputs", "scene", "run"], "msg": "Field required", "type": "missing"},
    ]  # fmt: skip
    doc = problem(422, "/problems/invalid-scene", errors=errors)
    with pytest.raises(t2c.ValidationFailed) as err:
        await get(mode, Script(answer(422, doc, **PROBLEM)))
    exc = err.value
    assert not exc.local and exc.type == "/problems/invalid-scene"
    assert exc.locations == [
        ("inputs", "scene", "bodies", 0, "material"),
        ("inputs", "scene", "run"),
    ]
    assert exc.errors[0].scene_loc == ("bodies", 0, "material")
    assert "bodies.0.material: unknown material 'x'" in str(exc)
    assert "run: Field required" in str(exc)
    limit = problem(
        422, "/problems/scene-over-limit", limit={"name": "max_discs", "value": 9, "maximum": 2}
    )
    with pytest.raises(t2c.ValidationFailed) as err:
        await get(mode, Script(answer(422, limit, **PROBLEM)))
    assert err.value.limit == {"name": "max_discs", "value": 9, "maximum": 2}
    assert err.value.errors == []


async def test_non_json_error_body(mode: Mode) -> None:
    html = Script(lambda: httpx.Response(502, text="<html>Bad Gateway</html>"))
    with pytest.raises(t2c.ServerError) as err:
        await get(mode, html, max_retries=0)
    assert err.value.problem["detail"] == "<html>Bad Gateway</html>"
    ok_but_not_json = Script(lambda: httpx.Response(200, text="hello"))
    with pytest.raises(t2c.Tsunami2DError, match="expected a JSON object"):
        await get(mode, ok_but_not_json)


async def test_headers_and_environment_fallbacks(
    mode: Mode, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("TSUNAMI2D_URL", "http://env-host:9000/prefix/")
    monkeypatch.setenv("TSUNAMI2D_API_KEY", "env-key")
    script = Script(answer(200, info()))
    client = mode.client(None, handler=script)  # type: ignore[arg-type]
    assert client.base_url == "http://env-host:9000/prefix"
    await mode(client.jobs.get, JOB)
    await mode(client.jobs.list, ["running", "accepted"], limit=5)
    await mode.close(client)
    first, listing = script.requests
    assert str(first.url) == f"http://env-host:9000/prefix/jobs/{JOB}"
    assert first.headers["authorization"] == "Bearer env-key"
    assert first.headers["user-agent"].startswith("tsunami2d-client/")
    assert listing.url.params.get_list("status") == ["running", "accepted"]
    assert listing.url.params["limit"] == "5"
    # arguments win over the environment
    explicit = Script(answer(200, info()))
    client = mode.client("http://arg-host", handler=explicit, api_key="arg-key")
    await mode(client.jobs.get, JOB)
    await mode.close(client)
    assert explicit.requests[0].url.host == "arg-host"
    assert explicit.requests[0].headers["authorization"] == "Bearer arg-key"


async def test_job_ids_are_quoted_into_one_path_segment(mode: Mode) -> None:
    script = Script(answer(404, problem(404, OGC + "no-such-job"), **PROBLEM))
    with pytest.raises(t2c.NotFound):
        await get(mode, script, "../processes/x?y=1")
    assert script.requests[0].url.raw_path == b"/jobs/..%2Fprocesses%2Fx%3Fy%3D1"


# -- wait ------------------------------------------------------------------------------------


async def test_wait_polls_with_growing_pauses(mode: Mode, sleeps: list[float]) -> None:
    running = answer(200, info())
    script = Script(
        running, running, running, running, running, answer(200, info("successful", 100))
    )
    job = await wait(mode, script, progress=False)
    assert job.status == "successful" and job.done and job.successful
    assert sleeps == [0.25, 0.375, 0.5625, 0.84375]


async def test_wait_honours_retry_after_of_the_status(mode: Mode, sleeps: list[float]) -> None:
    slow = answer(200, info(), **{"Retry-After": "3"})
    script = Script(slow, slow, slow, answer(200, info("successful", 100)))
    await wait(mode, script, progress=False)
    assert sleeps == [3.0, 3.0]


async def test_wait_progress_bar(
    mode: Mode, sleeps: list[float], capsys: pytest.CaptureFixture[str]
) -> None:
    script = Script(
        answer(200, info("accepted", 0)),
        answer(200, info("accepted", 0)),
        answer(200, info(progress=55, message="dynamic analysis: t = 3 s of 6 s; ETA 2 s")),
        answer(200, info("successful", 100, message="successful")),
    )
    await wait(mode, script, progress=True)
    err = capsys.readouterr().err
    assert f"job {JOB[:8]}" in err
    assert "100%" in err and "successful" in err


async def test_wait_timeout_failed_and_dismissed(mode: Mode, sleeps: list[float]) -> None:
    with pytest.raises(t2c.Timeout) as err:
        await wait(mode, Script(answer(200, info())), timeout=0, progress=False)
    assert err.value.job_id == JOB and "still running" in str(err.value)
    diagnosis = {"quantity": "zones outside the domain", "fix": "enlarge the domain"}
    exception = problem(500, "/problems/job-failed", jobID=JOB, diagnosis=diagnosis)
    failed = Script(answer(200, info()), answer(200, info("failed", 12, exception=exception)))
    with pytest.raises(t2c.JobFailed) as failure:
        await wait(mode, failed, progress=False)
    assert failure.value.diagnosis == diagnosis and failure.value.job_id == JOB
    assert "enlarge the domain" in str(failure.value)
    with pytest.raises(t2c.JobDismissed):
        await wait(mode, Script(answer(200, info("dismissed", 3))), progress=False)


@pytest.mark.parametrize("anyio_backend", ["trio"])
async def test_async_client_under_trio() -> None:
    script = Script(answer(503), answer(200, info("successful", 100)))  # a real backoff sleep
    async with t2c.AsyncClient("http://testserver", transport=httpx.MockTransport(script)) as c:
        job = await c.jobs.get(JOB)
        assert (await job.wait(progress=False)).successful
    assert len(script.requests) == 3
