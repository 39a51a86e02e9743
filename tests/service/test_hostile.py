"""Hostile input and faults (issue 25, items 2 and 4): every answer is a problem document, the
connection survives it, POST bodies must be JSON, and the settings that would silently open
the service are refused. In process; nothing here runs a simulation."""

from __future__ import annotations

import json
import logging
import pathlib
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future
from typing import Any

import httpx
import pytest
import uvicorn
from pydantic import ValidationError
from svc_helpers import box, execute, free_port, running_app

from tsunami2d_service import cli
from tsunami2d_service.app import create_app
from tsunami2d_service.outputs import OUTPUT_FILES, SERIES_FILES, write_json_atomic
from tsunami2d_service.settings import ANONYMOUS, Settings
from tsunami2d_service.submission import MAX_JSON_DEPTH

PROBLEM = "application/problem+json"
EXECUTE = "/processes/tsunami2d/execution"
JSON_HEADERS = {"Content-Type": "application/json"}


class IdleExecutor(Executor):
    """Takes jobs and never runs them: submissions stay cheap and nothing simulates."""

    def capacity(self) -> int:
        return 1

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        f: Future[Any] = Future()
        f.set_running_or_notify_cancel()
        return f

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass


def with_number(path: list[str | int], literal: str) -> bytes:
    """The execute body of the box scene with the number at ``path`` written as ``literal``
    (json.dumps cannot write 1e400)."""
    scene = box()
    node: Any = scene
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = 12345.678
    text = json.dumps(execute(scene))
    assert text.count("12345.678") == 1
    return text.replace("12345.678", literal).encode()


def assert_problem(r: httpx.Response, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == PROBLEM
    doc: dict[str, Any] = r.json()
    assert doc["status"] == status and "\n" not in doc["detail"]
    return doc


# -- item 2: the requests that were unhandled 500s -------------------------------------------------


@pytest.mark.anyio
async def test_list_bounds_are_422_naming_the_parameter(settings: Settings) -> None:
    async with running_app(settings, IdleExecutor()) as (c, _):
        doc = assert_problem(await c.get("/jobs", params={"offset": 2**63}), 422)
        assert doc["errors"][0]["loc"] == ["query", "offset"]
        assert "offset" in doc["detail"] and str(2**63 - 1) in doc["detail"]
        assert (await c.get("/jobs", params={"offset": 2**63 - 1})).json()["jobs"] == []
        for limit in (0, 1001, 2**63):
            doc = assert_problem(await c.get("/jobs", params={"limit": limit}), 422)
            assert doc["detail"].startswith("query parameter limit: "), doc


@pytest.mark.anyio
async def test_nesting_beyond_the_bound_is_400(settings: Settings) -> None:
    async with running_app(settings, IdleExecutor()) as (c, _):
        deep = b'{"inputs": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
        doc = assert_problem(await c.post(EXECUTE, content=deep, headers=JSON_HEADERS), 400)
        assert doc["type"] == "/problems/invalid-request"
        assert doc["limit"] == {"name": "max_json_depth", "maximum": MAX_JSON_DEPTH}
        assert f"at most {MAX_JSON_DEPTH} levels" in doc["detail"]
        just_over = b'{"x": ' + b"[" * MAX_JSON_DEPTH + b"]" * MAX_JSON_DEPTH + b"}"
        r = await c.post(EXECUTE, content=just_over, headers=JSON_HEADERS)
        assert r.status_code == 400 and "nested 33 levels" in r.json()["detail"]
        at_bound = b'{"x": ' + b"[" * (MAX_JSON_DEPTH - 1) + b"]" * (MAX_JSON_DEPTH - 1) + b"}"
        r = await c.post(EXECUTE, content=at_bound, headers=JSON_HEADERS)
        assert r.status_code == 422  # past the parser: no "inputs"
        # Brackets inside strings are text, not nesting.
        scene = box()
        scene["description"] = "[{" * 5000
        r = await c.post(EXECUTE, json=execute(scene))
        assert r.status_code == 201, r.text


@pytest.mark.anyio
@pytest.mark.parametrize(
    "path",
    [
        ["run", "duration"],
        ["materials", "water", "density"],
        ["materials", "wall", "normal_stiffness"],
        ["run", "gravity"],
        ["bodies", 0, "fill", "polygon", 2, 1],
    ],
)
async def test_numbers_that_overflow_to_infinity_are_422_at_their_field(
    settings: Settings, path: list[str | int]
) -> None:
    async with running_app(settings, IdleExecutor()) as (c, _):
        for literal in ("1e400", "-1.5E+999"):
            r = await c.post(EXECUTE, content=with_number(path, literal), headers=JSON_HEADERS)
            doc = assert_problem(r, 422)
            assert doc["type"] == "/problems/invalid-scene"
            assert doc["errors"][0]["loc"] == ["inputs", "scene", *path]
            assert literal in doc["detail"] and "finite" in doc["detail"]
        assert (await c.get("/jobs")).json()["jobs"] == []


@pytest.mark.anyio
async def test_an_infinite_sweep_value_is_422_at_the_grid(settings: Settings) -> None:
    body = {"inputs": {"scene": box(), "grid": {"run.duration": [0.01, 12345.678]}}}
    text = json.dumps(body).replace("12345.678", "1e400")
    async with running_app(settings, IdleExecutor()) as (c, _):
        r = await c.post("/processes/tsunami2d-sweep/execution", content=text, headers=JSON_HEADERS)
        doc = assert_problem(r, 422)
        assert doc["errors"][0]["loc"] == ["inputs", "grid", "run.duration", 1]


@pytest.mark.anyio
async def test_scenes_whose_cost_overflows_are_422_naming_the_field(settings: Settings) -> None:
    async with running_app(settings, IdleExecutor()) as (c, _):
        scene = box()
        scene["bodies"][0]["fill"]["radius"] = 1e-200  # radius**2 underflows to 0
        doc = assert_problem(await c.post(EXECUTE, json=execute(scene)), 422)
        assert doc["type"] == "/problems/scene-over-limit"
        assert doc["limit"]["name"] == "max_discs"
        assert doc["errors"][0]["loc"] == ["inputs", "scene", "bodies", 0, "fill", "radius"]
        assert doc["detail"].startswith("inputs.scene.bodies[0].fill.radius ")
        assert "larger radius" in doc["detail"]

        scene = box()
        scene["materials"]["water"]["density"] = 1e308  # finite, but the disc mass is not
        doc = assert_problem(await c.post(EXECUTE, json=execute(scene)), 422)
        assert doc["errors"][0]["loc"] == ["inputs", "scene", "materials", "water"]

        scene = box(time_step="auto", safety_factor=1e-308)  # steps = duration / dt is inf
        doc = assert_problem(await c.post(EXECUTE, json=execute(scene)), 422)
        assert doc["limit"]["name"] == "max_steps" and "run.safety_factor" in doc["detail"]
        assert (await c.get("/jobs")).json()["jobs"] == []


def _finished_job(app: Any) -> tuple[str, pathlib.Path]:
    """A successful job with every output file, made without a run."""
    services = app.state.services
    job_id = str(uuid.uuid4())
    services.store.insert(
        job_id=job_id,
        owner=ANONYMOUS,
        process_id="tsunami2d",
        scene="{}",
        scene_hash="h",
        engine_version="0",
        status="successful",
        outputs=["runup", "wall-forces", "gauges", "energy", "plan", "hdf5"],
    )
    d = services.scheduler.job_dir(job_id)
    d.mkdir(parents=True)
    series = {"time": [0.0], "elevation": [0.1], "inundation": [0.0]}
    write_json_atomic(d / OUTPUT_FILES["runup"], {"shores": {"right": series}})
    write_json_atomic(d / OUTPUT_FILES["wall-forces"], {"structures": {"right": {}}})
    write_json_atomic(d / SERIES_FILES["wall-forces"], {"structures": {"right": {"time": [0]}}})
    write_json_atomic(d / OUTPUT_FILES["gauges"], {"x": [0.1], "time": [0], "elevation": [[1]]})
    write_json_atomic(d / OUTPUT_FILES["energy"], {"time": [0]})
    (d / "result.h5").write_bytes(b"\x89HDF\r\n\x1a\n")
    return job_id, d


@pytest.mark.anyio
async def test_damaged_or_missing_result_files_are_500_result_damaged(
    settings: Settings,
) -> None:
    async with running_app(settings, IdleExecutor()) as (c, app):
        job, d = _finished_job(app)
        base = f"/jobs/{job}/results"
        for query in ("/runup?format=csv", "/wall-forces?series=true", "/gauges?format=csv"):
            assert (await c.get(base + query)).status_code == 200, query  # intact: served

        (d / OUTPUT_FILES["runup"]).write_text('{"shores": {"right": {"time": [0.0, ')
        (d / SERIES_FILES["wall-forces"]).write_text('{"structures": {"ri')
        (d / OUTPUT_FILES["gauges"]).unlink()
        (d / OUTPUT_FILES["energy"]).unlink()
        (d / "result.h5").unlink()
        damaged = {
            "/runup?format=csv": ("runup", "runup.json cannot be read"),
            "/wall-forces?series=true": ("wall-forces", "wall-forces-series.json cannot be read"),
            "/wall-forces?format=csv": ("wall-forces", "wall-forces-series.json cannot be read"),
            "/gauges": ("gauges", "gauges.json is missing"),
            "/gauges?format=csv": ("gauges", "gauges.json is missing"),
            "/energy": ("energy", "energy.json is missing"),
            "/hdf5": ("hdf5", "result.h5 is missing"),
        }
        for query, (output, why) in damaged.items():
            doc = assert_problem(await c.get(base + query), 500)
            assert doc["type"] == "/problems/result-damaged", query
            assert doc["output"] == output and doc["jobID"] == job
            assert why in doc["detail"] and str(d) not in doc["detail"]
        assert (await c.get(base + "/wall-forces")).status_code == 200  # that file is intact
        write_json_atomic(d / OUTPUT_FILES["runup"], {"shores": [1, 2]})  # JSON, wrong shape
        doc = assert_problem(await c.get(base + "/runup?format=csv"), 500)
        assert "runup.json has the wrong shape" in doc["detail"]

        # An output the job never had stays a 404.
        app.state.services.store.insert(
            job_id=(other := str(uuid.uuid4())),
            owner=ANONYMOUS,
            process_id="tsunami2d",
            scene="{}",
            scene_hash="h2",
            engine_version="0",
            status="successful",
            outputs=["runup", "plan", "hdf5"],
        )
        doc = assert_problem(await c.get(f"/jobs/{other}/results/gauges?format=csv"), 404)
        assert doc["type"] == "/problems/no-such-output"


@pytest.mark.anyio
async def test_an_unexpected_error_is_a_problem_with_the_request_id(
    settings: Settings, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    async with running_app(settings, IdleExecutor()) as (c, app):
        r = await c.get("/jobs")
        assert r.status_code == 200 and len(r.headers["x-request-id"]) == 32
        r = await c.get("/jobs", headers={"X-Request-ID": "trace-42"})
        assert r.headers["x-request-id"] == "trace-42"  # the caller's own id is kept
        r = await c.get("/jobs", headers={"X-Request-ID": "bad id\twith junk"})
        assert r.headers["x-request-id"] != "bad id\twith junk"

        def boom(*args: Any, **kwargs: Any) -> Any:
            raise RuntimeError("disk on fire")

        monkeypatch.setattr(app.state.services.store, "list_jobs", boom)
        with caplog.at_level(logging.ERROR, logger="tsunami2d_service"):
            r = await c.get("/jobs")  # ASGITransport re-raises what the app lets escape
        doc = assert_problem(r, 500)
        rid = r.headers["x-request-id"]
        assert doc["type"] == "/problems/internal-error" and doc["requestID"] == rid
        assert rid in doc["detail"] and "disk on fire" not in r.text  # no internals leak
        logged = [rec for rec in caplog.records if rid in rec.getMessage()]
        assert logged and logged[0].exc_info is not None
        assert "disk on fire" in str(logged[0].exc_info[1])


# -- the connection survives every one of them (a real server) -------------------------------------


@pytest.fixture
def live_server(settings: Settings) -> Iterator[tuple[int, Any]]:
    """The app under uvicorn in a thread of this process (so that tests can patch it)."""
    app = create_app(settings, executor=IdleExecutor())
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="critical"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "uvicorn did not start"
        time.sleep(0.02)
    yield port, app
    server.should_exit = True
    thread.join(15)


def _exchange(sock: socket.socket, method: str, path: str, body: bytes = b"") -> int | None:
    """One HTTP/1.1 request on ``sock``; its status, or None if the server hung up."""
    head = f"{method} {path} HTTP/1.1\r\nHost: t\r\nContent-Length: {len(body)}\r\n"
    if body:
        head += "Content-Type: application/json\r\n"
    try:
        sock.sendall(head.encode() + b"\r\n" + body)
        buf = b""
        while b"\r\n\r\n" not in buf:
            chunk = sock.recv(65536)
            if not chunk:
                return None
            buf += chunk
        header, _, rest = buf.partition(b"\r\n\r\n")
        lines = header.decode("latin-1").split("\r\n")
        length = next(int(v) for k, _, v in (x.partition(":") for x in lines[1:])
                      if k.lower() == "content-length")  # fmt: skip
        while len(rest) < length:
            chunk = sock.recv(65536)
            if not chunk:
                return None
            rest += chunk
        return int(lines[0].split()[1])
    except (ConnectionResetError, BrokenPipeError):
        return None


def test_the_connection_survives_every_error(
    live_server: tuple[int, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    port, app = live_server
    radius = box()
    radius["bodies"][0]["fill"]["radius"] = 1e-200
    bad = [
        ("GET", "/jobs?offset=9223372036854775808", b"", 422),
        ("POST", EXECUTE, b'{"inputs": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", 400),
        ("POST", EXECUTE, with_number(["run", "duration"], "1e400"), 422),
        ("POST", EXECUTE, json.dumps(execute(radius)).encode(), 422),
    ]
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        for method, path, body, status in bad:
            assert _exchange(sock, method, path, body) == status, path
            assert _exchange(sock, "GET", "/jobs") == 200, f"connection lost after {path}"

        def boom(*args: Any, **kwargs: Any) -> Any:
            raise RuntimeError("unexpected")

        monkeypatch.setattr(app.state.services.store, "list_jobs", boom)
        assert _exchange(sock, "GET", "/jobs") == 500
        assert _exchange(sock, "GET", "/processes") == 200, "connection lost after a 500"


# -- item 4: content type, the quota without auth, the keys setting ------------------------------


@pytest.mark.anyio
async def test_post_bodies_must_be_declared_json(settings: Settings) -> None:
    body = json.dumps(execute(box()))
    async with running_app(settings, IdleExecutor()) as (c, _):
        for headers in (
            {"Content-Type": "text/plain"},
            {"Content-Type": "text/plain;charset=UTF-8"},
            {},
        ):
            r = await c.post(EXECUTE, content=body, headers=headers)
            doc = assert_problem(r, 415)
            assert doc["type"] == "/problems/unsupported-media-type"
            assert "application/json" in doc["detail"]
        form = await c.post(EXECUTE, data={"inputs": body})  # an HTML form's post
        assert assert_problem(form, 415)["detail"].startswith(
            "Content-Type is 'application/x-www-form-urlencoded'"
        )
        multipart = await c.post(EXECUTE, files={"inputs": ("scene.json", body)})
        assert multipart.status_code == 415
        sweep = await c.post("/processes/tsunami2d-sweep/execution", content=body)
        assert sweep.status_code == 415
        assert (await c.get("/jobs")).json()["jobs"] == []  # none of them created a job
        ok = await c.post(
            EXECUTE, content=body, headers={"Content-Type": "Application/JSON; charset=utf-8"}
        )
        assert ok.status_code == 201, ok.text


@pytest.mark.anyio
async def test_without_auth_the_quota_counts_per_client_address(
    tmp_path: pathlib.Path, caplog: pytest.LogCaptureFixture
) -> None:
    s = Settings(
        data_dir=tmp_path / "d", numba_threads=1, warm_up=False, max_queued_jobs_per_client=1
    )
    with caplog.at_level(logging.WARNING, logger="tsunami2d_service"):
        async with running_app(s, IdleExecutor()) as (c, app):
            assert any("single user" in r.getMessage() for r in caplog.records)

            def client(host: str) -> httpx.AsyncClient:
                transport = httpx.ASGITransport(app=app, client=(host, 1234))
                return httpx.AsyncClient(transport=transport, base_url="http://testserver")

            async with client("10.0.0.1") as a, client("10.0.0.2") as b:
                assert (await a.post(EXECUTE, json=execute(box()))).status_code == 201
                r = await a.post(EXECUTE, json=execute(box(duration=0.02)))
                doc = assert_problem(r, 429)
                assert "10.0.0.1" in doc["detail"]
                r = await b.post(EXECUTE, json=execute(box(duration=0.03)))  # not blocked by a
                assert r.status_code == 201, r.text
                sweep = {"inputs": {"scene": box(), "grid": {"run.duration": [0.04]}}}
                r = await b.post("/processes/tsunami2d-sweep/execution", json=sweep)
                assert r.status_code == 429  # b's one slot is taken
                # One user: both see both jobs.
                assert (await b.get("/jobs")).json()["numberReturned"] == 2


@pytest.mark.anyio
async def test_with_auth_the_quota_stays_per_key(
    tmp_path: pathlib.Path, caplog: pytest.LogCaptureFixture
) -> None:
    s = Settings(
        data_dir=tmp_path / "d",
        numba_threads=1,
        warm_up=False,
        max_queued_jobs_per_client=1,
        api_keys="k1",  # type: ignore[arg-type]
    )
    key = {"Authorization": "Bearer k1"}
    with caplog.at_level(logging.WARNING, logger="tsunami2d_service"):
        async with running_app(s, IdleExecutor()) as (_, app):
            assert not any("single user" in r.getMessage() for r in caplog.records)
            transports = [
                httpx.ASGITransport(app=app, client=(h, 1)) for h in ("10.0.0.1", "10.0.0.2")
            ]
            async with httpx.AsyncClient(transport=transports[0], base_url="http://t") as a:
                assert (await a.post(EXECUTE, json=execute(box()), headers=key)).status_code == 201
            async with httpx.AsyncClient(transport=transports[1], base_url="http://t") as b:
                r = await b.post(EXECUTE, json=execute(box(duration=0.02)), headers=key)
                assert r.status_code == 429 and "you have 1" in r.json()["detail"]


@pytest.mark.parametrize("value", [",", " ", " , ,"])
def test_api_keys_that_name_no_key_are_refused(
    value: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    tmp_path: pathlib.Path,
) -> None:
    with pytest.raises(ValidationError, match="names no key"):
        Settings(api_keys=value)  # type: ignore[arg-type]
    monkeypatch.setenv("TSUNAMI2D_API_KEYS", value)
    with pytest.raises(ValidationError, match="TSUNAMI2D_API_KEYS"):
        Settings()

    def never(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("the server started")

    monkeypatch.setattr(uvicorn, "run", never)
    monkeypatch.setattr(uvicorn.Server, "run", never)
    assert cli.main(["--data-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "TSUNAMI2D_API_KEYS" in err and "names no key" in err and "Traceback" not in err
    monkeypatch.setenv("TSUNAMI2D_API_KEYS", "")  # empty is the documented "no auth"
    assert Settings().auth_enabled is False
