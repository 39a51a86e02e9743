"""Integrity and leaks (issue 25, item 5): every stored output carries its SHA-256 (manifest),
verified when served (a damaged file is a 500 result-damaged, the job marked, never the bytes)
and sent as ETag and Digest; the reuse of a result stays within one owner; stalled request
heads and bodies are cut off by the server's timeouts."""

from __future__ import annotations

import base64
import hashlib
import json
import os
import pathlib
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import uvicorn
from svc_helpers import BOX, GateExecutor, execute, free_port, running_app, wait_status

from tsunami2d_service.app import create_app
from tsunami2d_service.outputs import DIGESTS, MANIFEST, Damaged, DigestCache
from tsunami2d_service.server import uvicorn_config
from tsunami2d_service.settings import Settings

EXECUTE = "/processes/tsunami2d/execution"
DAMAGED = "/problems/result-damaged"


def digest_header(data: bytes) -> str:
    return "sha-256=" + base64.b64encode(hashlib.sha256(data).digest()).decode()


async def _run(c: httpx.AsyncClient, headers: dict[str, str] | None = None) -> dict[str, Any]:
    r = await c.post(EXECUTE, json=execute(BOX), headers=headers)
    assert r.status_code == 201, r.text
    return await wait_status(c, r.json()["jobID"], ("successful", "failed"), headers=headers)


@pytest.mark.anyio
async def test_outputs_carry_their_sha256_and_damage_is_never_served(settings: Settings) -> None:
    async with running_app(settings, GateExecutor(open=True)) as (c, app):
        done = await _run(c)
        assert done["status"] == "successful", done
        job = done["jobID"]
        d = app.state.services.scheduler.job_dir(job)
        files = json.loads((d / MANIFEST).read_text())["files"]
        assert {"result.h5", "runup.json", "gauges.json", "wall-forces-series.json"} <= set(files)
        for name, entry in files.items():  # recorded when the job finished
            data = (d / name).read_bytes()
            assert entry == {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}

        base = f"/jobs/{job}/results"
        before = DIGESTS.hashed
        for _ in range(2):
            h5 = await c.get(base + "/hdf5")
            assert h5.status_code == 200
            assert h5.headers["etag"] == f'"{files["result.h5"]["sha256"]}"'
            assert h5.headers["digest"] == digest_header(h5.content)
        assert DIGESTS.hashed - before == 1  # verified once, then known by (inode, size, mtime)
        csv = await c.get(base + "/runup?format=csv")  # made in memory: its own digest
        assert csv.headers["digest"] == digest_header(csv.content)
        series = await c.get(base + "/wall-forces?series=true")
        assert series.headers["digest"] == digest_header(series.content)

        # Damage: a truncated HDF5 file, garbage of the same size, a missing file.
        h5_path = d / "result.h5"
        with open(h5_path, "r+b") as fh:
            fh.truncate(h5_path.stat().st_size // 2)
        runup = d / "runup.json"
        runup.write_bytes(b"#" * runup.stat().st_size)  # same size: only the hash sees it
        (d / "gauges.json").unlink()
        for query, output in [("/hdf5", "hdf5"), ("/runup", "runup"),
                              ("/runup?format=csv", "runup"), ("/gauges", "gauges")]:  # fmt: skip
            r = await c.get(base + query)
            assert r.status_code == 500, query
            assert r.headers["content-type"] == "application/problem+json"
            doc = r.json()
            assert doc["type"] == DAMAGED and doc["output"] == output, doc
            assert b"###" not in r.content and "digest" not in r.headers
        assert (await c.get(base + "/energy")).status_code == 200  # intact: still served
        info = (await c.get(f"/jobs/{job}")).json()
        marked = {e["output"]: e for e in info["resultDamaged"]}
        assert set(marked) == {"hdf5", "runup", "gauges"}
        assert "SHA-256" in marked["runup"]["detail"] and "bytes" in marked["hdf5"]["detail"]
        assert "missing" in marked["gauges"]["detail"]

        # A damaged job is no source for reuse: the same scene runs again.
        again = await _run(c)
        assert again["status"] == "successful" and "reusedResult" not in again


def test_the_digest_cache_hashes_each_file_version_once(tmp_path: pathlib.Path) -> None:
    cache = DigestCache()
    f = tmp_path / "result.h5"
    f.write_bytes(b"a" * 1000)
    good = {"size": 1000, "sha256": hashlib.sha256(b"a" * 1000).hexdigest()}
    assert cache.verify(f, good) == good["sha256"] and cache.hashed == 1
    assert cache.verify(f, good) == good["sha256"] and cache.hashed == 1  # cached
    f.write_bytes(b"b" * 1000)  # rewritten in place: a new mtime, hashed again
    os.utime(f, ns=(time.time_ns(), time.time_ns() + 10**9))
    with pytest.raises(Damaged, match="SHA-256"):
        cache.verify(f, good)
    assert cache.hashed == 2
    f.write_bytes(b"a" * 10)
    with pytest.raises(Damaged, match="10 bytes"):  # truncated: refused without hashing
        cache.verify(f, good)
    assert cache.hashed == 2


@pytest.mark.anyio
async def test_reuse_stays_within_one_owner(tmp_path: pathlib.Path) -> None:
    s = Settings(data_dir=tmp_path / "d", numba_threads=1, warm_up=False, poll_interval=0.05,
                 api_keys="alice-key,bob-key")  # type: ignore[arg-type]  # fmt: skip
    alice = {"Authorization": "Bearer alice-key"}
    bob = {"Authorization": "Bearer bob-key"}
    async with running_app(s, GateExecutor(open=True)) as (c, _):
        first = await _run(c, alice)
        assert first["status"] == "successful" and "reusedResult" not in first
        # Bob's identical scene runs on its own: nothing tells him that Alice ran it.
        r = await c.post(EXECUTE, json=execute(BOX), headers=bob)
        assert r.status_code == 201 and "reusedResult" not in r.json()
        assert "reused" not in r.json()["message"]
        theirs = await wait_status(c, r.json()["jobID"], ("successful", "failed"), headers=bob)
        assert theirs["status"] == "successful" and "reusedResult" not in theirs
        # Alice's own repeat is reused.
        r = await c.post(EXECUTE, json=execute(BOX), headers=alice)
        assert r.status_code == 201 and r.json()["reusedResult"] is True


# -- item 5: stalled requests ----------------------------------------------------------------------


@pytest.fixture
def timed_server(settings: Settings) -> Iterator[int]:
    """The app under uvicorn as ``tsunami2d serve`` configures it, with short timeouts."""
    s = settings.model_copy(update={"header_timeout": 0.6, "body_timeout": 0.6})
    app = create_app(s, executor=GateExecutor())
    port = free_port()
    server = uvicorn.Server(
        uvicorn_config(app, s, host="127.0.0.1", port=port, log_level="critical")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "uvicorn did not start"
        time.sleep(0.02)
    yield port
    server.should_exit = True
    thread.join(15)


def _closed_after(sock: socket.socket, limit: float) -> tuple[float, bytes]:
    """Seconds until the server closed ``sock`` (at most ``limit``), and what it sent."""
    t0 = time.monotonic()
    sock.settimeout(limit)
    got = b""
    try:
        while chunk := sock.recv(65536):
            got += chunk
    except TimeoutError:
        raise AssertionError(f"the connection is still open after {limit} s") from None
    except ConnectionResetError:
        pass
    return time.monotonic() - t0, got


def test_stalled_heads_and_bodies_are_cut_off(timed_server: int) -> None:
    port = timed_server
    # Nothing sent at all, then half a request head.
    for first in (b"", b"GET /jobs HTTP/1.1\r\nHost: t\r\nX-Slow: "):
        with socket.create_connection(("127.0.0.1", port)) as sock:
            sock.sendall(first)
            took, got = _closed_after(sock, 3.0)
            assert 0.4 < took < 2.0 and got.startswith(b"HTTP/1.1 408"), (first, took, got)
    # A kept-alive connection: one full request, then half of the next one.
    with socket.create_connection(("127.0.0.1", port)) as sock:
        sock.sendall(b"GET /processes HTTP/1.1\r\nHost: t\r\n\r\n")
        time.sleep(0.3)
        sock.sendall(b"GET /jobs HTTP/1.1\r\nHo")
        took, got = _closed_after(sock, 3.0)
        assert got.startswith(b"HTTP/1.1 200") and b"HTTP/1.1 408" in got and took < 2.0
    # A body that stops halfway: 408 problem+json, and the connection closed.
    body = json.dumps(execute(BOX)).encode()
    with socket.create_connection(("127.0.0.1", port)) as sock:
        sock.sendall(
            f"POST {EXECUTE} HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n".encode()
            + body[: len(body) // 2]
        )
        took, got = _closed_after(sock, 3.0)
        head, _, rest = got.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 408") and b"application/problem+json" in head
        assert json.loads(rest)["type"] == "/problems/request-timeout" and took < 2.0
    # A prompt request still works.
    r = httpx.get(f"http://127.0.0.1:{port}/processes", timeout=5)
    assert r.status_code == 200
