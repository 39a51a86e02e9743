"""The service on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes on
127.0.0.1 and a real ``tsunami2d serve`` with ``TSUNAMI2D_EXECUTOR=dask://...`` (no mocks).

The tests of this module share one cluster and one server and run in file order: the last two
kill a worker and the scheduler."""

from __future__ import annotations

import copy
import json
import pathlib
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from dask_helpers import DaskCluster
from svc_helpers import Server, box, execute

import tsunami2d

pytest.importorskip("distributed")

SWEEP = "/processes/tsunami2d-sweep/execution"


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DaskCluster]:
    c = DaskCluster(tmp_path_factory.mktemp("dask"), workers=2)
    try:
        c.start()
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def service(cluster: DaskCluster, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = Server(
        tmp_path_factory.mktemp("dask-e2e") / "data",
        TSUNAMI2D_EXECUTOR=cluster.address.replace("tcp://", "dask://"),
        TSUNAMI2D_PROGRESS_INTERVAL="0.1",
        TSUNAMI2D_CANCEL_POLL_INTERVAL="0.1",
        TSUNAMI2D_DASK_CONNECT_TIMEOUT="5",
    )
    try:
        srv.start()
        yield srv
    finally:
        srv.stop()


def get(url: str) -> dict[str, Any]:
    return dict(httpx.get(url, timeout=10).json())


def wait(url: str, until: Any, timeout: float = 90.0, what: str = "") -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        doc = get(url)
        if until(doc):
            return doc
        assert time.monotonic() < deadline, f"{what}: {doc}"
        time.sleep(0.05)


def finished(doc: dict[str, Any]) -> bool:
    return doc["status"] not in ("accepted", "running")


def scheduler_tasks(cluster: DaskCluster) -> dict[str, str]:
    """Key -> state of every task the Dask scheduler holds now."""
    from distributed import Client

    def tasks(dask_scheduler: Any) -> dict[str, str]:
        return {str(k): ts.state for k, ts in dask_scheduler.tasks.items()}

    with Client(cluster.address, timeout=5, set_as_default=False) as c:
        return dict(c.run_on_scheduler(tasks))


def wait_idle(cluster: DaskCluster, timeout: float = 60.0) -> None:
    """Until no Dask worker is processing anything (the service's warm-up tasks are done)."""
    from distributed import Client

    def busy(dask_scheduler: Any) -> int:
        return sum(len(ws.processing) for ws in dask_scheduler.workers.values())

    deadline = time.monotonic() + timeout
    with Client(cluster.address, timeout=5, set_as_default=False) as c:
        while c.run_on_scheduler(busy):
            assert time.monotonic() < deadline, "the Dask workers stay busy"
            time.sleep(0.1)


def point_scene(params: dict[str, Any]) -> dict[str, Any]:
    scene = copy.deepcopy(box())
    for path, value in params.items():
        node: Any = scene
        *head, last = path.split(".")
        for segment in head:
            node = node[int(segment)] if isinstance(node, list) else node[segment]
        node[last] = value
    return scene


def submit_sweep(url: str, grid: dict[str, Any]) -> str:
    r = httpx.post(url + SWEEP, json={"inputs": {"scene": box(), "grid": grid}}, timeout=60)
    assert r.status_code == 201, r.text
    return str(r.json()["jobID"])


def test_sweep_on_dask_equals_direct_engine_runs(
    service: Server, cluster: DaskCluster, tmp_path: pathlib.Path
) -> None:
    url = service.url
    health = get(url + "/health")
    assert health["workers"]["executor"] == "dask" and health["workers"]["alive"] == 2
    assert health["workers"]["warm_up_seconds"] > 0  # one worker warmed the JIT cache first
    wait_idle(cluster)  # both workers free, so that the points spread over both
    grid = {"run.duration": [0.03, 0.05], "materials.water.density": [900.0, 1000.0]}
    sweep = submit_sweep(url, grid)
    done = wait(f"{url}/jobs/{sweep}", finished, what="sweep")
    assert done["status"] == "successful", done
    table = get(f"{url}/jobs/{sweep}/results/sweep")
    assert len(table["points"]) == 4
    for p in table["points"]:
        assert p["status"] == "successful", p
        ref_path = tmp_path / f"direct-{p['point']}.h5"
        tsunami2d.simulate(point_scene(p["parameters"]), ref_path)
        ref = tsunami2d.open_result(ref_path)
        assert p["runup"]["right"]["max_elevation"] == ref.runup["right"].max_elevation
        assert p["runup"]["right"]["max_inundation"] == ref.runup["right"].max_inundation
        for wall in ("right", "floor"):
            assert p["walls"][wall]["peak_normal_force"] == ref.walls[wall].peak_normal[0]
            assert p["walls"][wall]["peak_horizontal_force"] == ref.walls[wall].peak_horizontal[0]
        # The HDF5 file the worker returned and the service stored is the engine's result.
        served = tmp_path / f"served-{p['point']}.h5"
        served.write_bytes(httpx.get(f"{url}/jobs/{p['jobID']}/results/hdf5", timeout=30).content)
        got = tsunami2d.open_result(served)
        assert list(got.walls["floor"].force[:, 1]) == list(ref.walls["floor"].force[:, 1])
    assert table["points"][0]["walls"]["floor"]["peak_normal_force"] > 0
    # Progress came back through Dask worker events, from both workers.
    from distributed import Client

    with Client(cluster.address, timeout=5, set_as_default=False) as c:
        events = [msg for _, msg in c.get_events("tsunami2d-progress")]
    ids = {p["jobID"] for p in table["points"]}
    assert ids <= {e["job"] for e in events}
    assert len({e["worker"] for e in events if e["job"] in ids}) == 2


def test_cancel_a_running_dask_job(service: Server, cluster: DaskCluster) -> None:
    url = service.url
    r = httpx.post(url + "/processes/tsunami2d/execution", json=execute(box(duration=60.0)))
    job = r.json()["jobID"]
    wait(f"{url}/jobs/{job}", lambda d: d["status"] == "running" and d["progress"] >= 1)
    # The Dask task's key is the job id.
    assert scheduler_tasks(cluster).get(job) == "processing"
    t0 = time.monotonic()
    assert httpx.delete(f"{url}/jobs/{job}").json()["status"] == "dismissed"
    wait(url + "/health", lambda h: h["workers"]["active_jobs"] == 0, timeout=10, what="stop")
    stopped = time.monotonic() - t0
    assert stopped < 5.0
    assert job not in scheduler_tasks(cluster)  # released on the cluster too
    doc = get(f"{url}/jobs/{job}")
    assert doc["status"] == "dismissed" and doc["progress"] < 50
    # The worker is free: a new job runs at once.
    r = httpx.post(url + "/processes/tsunami2d/execution", json=execute(box(duration=0.02)))
    assert wait(f"{url}/jobs/{r.json()['jobID']}", finished, timeout=30)["status"] == "successful"


def test_killing_a_worker_during_a_sweep_loses_no_point(
    service: Server, cluster: DaskCluster
) -> None:
    url = service.url
    # About 0.7 s each on this machine: long enough to be caught running.
    durations = [3.0, 3.25, 3.5, 3.75, 4.0, 4.25]
    sweep = submit_sweep(url, {"run.duration": durations})
    children = [
        j["jobID"]
        for j in get(url + "/jobs?processID=tsunami2d&limit=1000")["jobs"]
        if j.get("sweep", {}).get("jobID") == sweep
    ]
    assert len(children) == 6
    # Kill the first worker once both workers run a point of the sweep.
    wait(
        f"{url}/jobs/{sweep}",
        lambda d: sum(get(f"{url}/jobs/{c}")["status"] == "running" for c in children) == 2,
        what="two points running",
    )
    from distributed import Client

    with Client(cluster.address, timeout=5, set_as_default=False) as c:
        workers = c.scheduler_info(n_workers=-1)["workers"]
    killed = next(a for a, w in workers.items() if w["name"] == "w1")
    cluster.kill_worker(cluster.workers[0])
    done = wait(f"{url}/jobs/{sweep}", finished, timeout=120, what="sweep after the kill")
    assert done["status"] == "successful", done
    table = get(f"{url}/jobs/{sweep}/results/sweep")
    assert [p["parameters"]["run.duration"] for p in table["points"]] == durations
    assert all(p["status"] == "successful" for p in table["points"]), table
    assert all(p["runup"]["right"]["max_elevation"] is not None for p in table["points"])
    # A point that was running on the killed worker was run again on the other one.
    with Client(cluster.address, timeout=5, set_as_default=False) as c:
        events = [msg for _, msg in c.get_events("tsunami2d-progress")]
    ran_on = {c: {e["worker"] for e in events if e["job"] == c} for c in children}
    assert any(killed in w and len(w) == 2 for w in ran_on.values()), ran_on
    health = wait(url + "/health", lambda h: h["workers"]["alive"] == 1, timeout=20)
    assert health["workers"]["alive"] == 1


def test_a_scheduler_restart_loses_no_job(service: Server, cluster: DaskCluster) -> None:
    url = service.url
    cluster.start_worker()  # back to two workers
    cluster.wait_workers(2)
    jobs = [
        httpx.post(
            url + "/processes/tsunami2d/execution", json=execute(box(duration=d)), timeout=30
        ).json()["jobID"]
        for d in (10.0, 0.06, 0.07)
    ]
    wait(f"{url}/jobs/{jobs[0]}", lambda d: d["status"] == "running" and d["progress"] >= 1)
    cluster.kill_scheduler()
    # A new scheduler on the same port. The service's client reconnects by itself; workers
    # without a nanny (as here) stop with their scheduler, so new ones are started (under a
    # nanny, the default of `dask worker`, they come back by themselves).
    cluster.start_scheduler()
    cluster.start_worker()
    cluster.start_worker()
    for job in jobs:
        doc = wait(f"{url}/jobs/{job}", finished, timeout=120, what="after the restart")
        assert doc["status"] == "successful", doc
    first = get(f"{url}/jobs/{jobs[0]}")
    assert first.get("attempt", 1) >= 2  # it was resubmitted, not lost
    runup = get(f"{url}/jobs/{jobs[0]}/results/runup")
    assert runup["shores"]["right"]["max_elevation"] is not None
    assert json.loads(json.dumps(get(url + "/health")["workers"]))["reconnects"] >= 1
