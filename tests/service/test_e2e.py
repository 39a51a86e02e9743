"""End to end against a real ``tsunami2d serve`` (uvicorn, one spawn worker) on 127.0.0.1."""

from __future__ import annotations

import json
import pathlib
import time
from typing import Any

import httpx
import numpy as np
import pytest
from svc_helpers import Server, execute, pid_alive, seed

import tsunami2d


def submit(url: str, scene: dict[str, Any], **headers: str) -> str:
    r = httpx.post(
        f"{url}/processes/tsunami2d/execution", json=execute(scene), headers=headers, timeout=30
    )
    assert r.status_code == 201, r.text
    assert r.headers["location"] == f"{url}/jobs/{r.json()['jobID']}"
    return str(r.json()["jobID"])


def status(url: str, job: str) -> dict[str, Any]:
    return dict(httpx.get(f"{url}/jobs/{job}", timeout=10).json())


def wait(url: str, job: str, until: Any, timeout: float = 120.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        doc = status(url, job)
        if until(doc):
            return doc
        assert time.monotonic() < deadline, doc
        time.sleep(0.05)


def busy(url: str) -> int:
    return int(httpx.get(f"{url}/health", timeout=10).json()["workers"]["busy"])


def test_seed_case_matches_a_direct_engine_run(server: Server, tmp_path: pathlib.Path) -> None:
    # 12 s of the seed case: the wave reaches the cliff at about 11 s, so the wall force is
    # not trivially zero.
    scene = seed(duration=12.0)
    url = server.url
    job = submit(url, scene)
    done = wait(url, job, lambda d: d["status"] not in ("accepted", "running"))
    assert done["status"] == "successful", done
    assert done["progress"] == 100

    runup = httpx.get(f"{url}/jobs/{job}/results/runup").json()
    walls = httpx.get(f"{url}/jobs/{job}/results/wall-forces?series=true").json()
    r = httpx.get(f"{url}/jobs/{job}/results/hdf5")
    assert r.status_code == 200 and r.headers["content-type"] == "application/x-hdf5"
    served = tmp_path / "served.h5"
    served.write_bytes(r.content)

    # The same scene run directly (one Numba thread here and in the server's worker).
    direct = tmp_path / "direct.h5"
    tsunami2d.simulate(json.loads(json.dumps(scene)), direct)
    ref = tsunami2d.open_result(direct)
    got = tsunami2d.open_result(served)

    shore = ref.runup["right_shore"]
    ru = runup["shores"]["right_shore"]
    assert ru["max_elevation"] == shore.max_elevation
    assert ru["time_of_max_elevation"] == shore.time_of_max_elevation
    assert ru["max_inundation"] == shore.max_inundation
    np.testing.assert_array_equal(np.array(ru["elevation"], dtype=float), shore.elevation)
    cliff = ref.walls["cliff"]
    wc = walls["structures"]["cliff"]
    assert wc["peak_normal_force"]["value"] == cliff.peak_normal[0] > 0
    assert wc["peak_normal_force"]["time"] == cliff.peak_normal[1]
    assert wc["peak_horizontal_force"]["value"] == cliff.peak_horizontal[0]
    assert wc["peak_moment"]["value"] == cliff.peak_moment[0]
    assert wc["impulse_normal"] == cliff.impulse_normal
    np.testing.assert_array_equal(
        np.array(wc["series"]["normal"], dtype=float), cliff.force_nt[:, 0]
    )
    # the served HDF5 holds the same numbers
    np.testing.assert_array_equal(got.runup["right_shore"].elevation, shore.elevation)
    np.testing.assert_array_equal(got.walls["cliff"].force, cliff.force)
    np.testing.assert_array_equal(got.gauges.elevation, ref.gauges.elevation)
    np.testing.assert_array_equal(got.energy.kinetic, ref.energy.kinetic)
    assert got.scene == ref.scene


def test_cancel_a_running_job(server: Server) -> None:
    url = server.url
    job = submit(url, seed(duration=600.0))
    # progress moves smoothly through the dynamic phase, with simulated time and ETA
    seen: list[int] = []
    doc = wait(url, job, lambda d: d["progress"] >= 11)
    deadline = time.monotonic() + 20.0
    while len(set(seen)) < 3 and time.monotonic() < deadline:
        doc = status(url, job)
        seen.append(doc["progress"])
        time.sleep(0.1)
    assert doc["status"] == "running"
    assert "dynamic analysis: t = " in doc["message"] and "ETA" in doc["message"]
    assert seen == sorted(seen) and len(set(seen)) >= 3, seen
    assert busy(url) == 1

    t0 = time.monotonic()
    d = httpx.delete(f"{url}/jobs/{job}")
    assert d.status_code == 200 and d.json()["status"] == "dismissed"
    while busy(url):
        assert time.monotonic() - t0 < 5.0, "the worker was not freed within 5 s"
        time.sleep(0.05)
    assert status(url, job)["status"] == "dismissed"
    assert httpx.get(f"{url}/jobs/{job}/results/runup").status_code == 404
    assert not (server.data_dir / "jobs" / job).exists()
    # the freed worker takes the next job
    nxt = submit(url, seed(duration=0.5))
    assert wait(url, nxt, lambda d: d["status"] == "successful", timeout=60)


def test_restart_with_queued_and_running_jobs(tmp_path: pathlib.Path) -> None:
    data = tmp_path / "data"
    srv = Server(data).start()
    try:
        running = submit(srv.url, seed(duration=600.0))
        queued = submit(srv.url, seed(duration=0.5))
        wait(srv.url, running, lambda d: d["status"] == "running" and d["progress"] > 0)
        assert status(srv.url, queued)["status"] == "accepted"
        workers = srv.worker_pids()
        srv.kill()  # a crash: no shutdown at all
        deadline = time.monotonic() + 10
        while any(pid_alive(p) for p in workers):  # orphaned workers stop by themselves
            assert time.monotonic() < deadline, "an orphaned worker kept running"
            time.sleep(0.1)

        srv = Server(data).start()  # restart_policy "rerun" (the default)
        doc = wait(srv.url, running, lambda d: d["status"] == "running" and d["progress"] > 0)
        assert doc["attempt"] == 2
        assert doc["message"].startswith("attempt 2: ")
        health = httpx.get(f"{srv.url}/health").json()
        assert health["recovered_at_start"]["requeued"] == 1
        assert status(srv.url, queued)["status"] == "accepted"
        httpx.delete(f"{srv.url}/jobs/{running}")
        done = wait(srv.url, queued, lambda d: d["status"] not in ("accepted", "running"))
        assert done["status"] == "successful", done
        finished_runup = httpx.get(f"{srv.url}/jobs/{queued}/results/runup").json()

        third = submit(srv.url, seed(duration=599.0))
        wait(srv.url, third, lambda d: d["status"] == "running" and d["progress"] > 0)
        srv.stop()  # graceful: the running job stays "running" in the table

        srv = Server(data, TSUNAMI2D_RESTART_POLICY="fail").start()
        doc = status(srv.url, third)
        assert doc["status"] == "failed"
        assert "interrupted by restart" in doc["message"]
        assert doc["exception"]["title"] == "Interrupted by restart"
        # finished results stay served across restarts
        assert httpx.get(f"{srv.url}/jobs/{queued}/results/runup").json() == finished_runup
        assert status(srv.url, running)["status"] == "dismissed"
    finally:
        srv.stop()


def test_auth_against_the_real_server(tmp_path: pathlib.Path) -> None:
    srv = Server(tmp_path / "data", TSUNAMI2D_API_KEYS="k-one,k-two").start()
    try:
        assert httpx.get(f"{srv.url}/").status_code == 200
        assert httpx.get(f"{srv.url}/health").status_code == 200
        r = httpx.get(f"{srv.url}/jobs")
        assert r.status_code == 401
        assert r.headers["content-type"] == "application/problem+json"
        one = {"Authorization": "Bearer k-one"}
        two = {"Authorization": "Bearer k-two"}
        job = submit(srv.url, seed(duration=0.5), **one)
        assert httpx.get(f"{srv.url}/jobs/{job}", headers=one).status_code == 200
        assert httpx.get(f"{srv.url}/jobs/{job}", headers=two).status_code == 404
    finally:
        srv.stop()


@pytest.mark.parametrize("argv", [["serve", "--help"]])
def test_serve_is_a_tsunami2d_subcommand(argv: list[str], capsys: Any) -> None:
    from tsunami2d.cli import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--workers" in out and "--data-dir" in out and "--port" in out
