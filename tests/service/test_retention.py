"""Retention (issue 25 item 1): old finished jobs' rows and files are deleted by age and by a
disk quota, never a queued or running job, never a result being served; the scheduler runs it
periodically. Nothing here simulates."""

from __future__ import annotations

import os
import pathlib
import time
import uuid
from typing import Any

import anyio
import pytest
from svc_helpers import running_app

from tsunami2d_service.jobs.store import JobStore
from tsunami2d_service.outputs import MANIFEST, RESULT_FILE, write_json_atomic
from tsunami2d_service.retention import ORPHAN_AGE, Leases, apply_retention
from tsunami2d_service.settings import ANONYMOUS, Settings

DAY = 86400.0


def _job(store: JobStore, jobs_dir: pathlib.Path, status: str, size: int = 0, **kw: Any) -> str:
    job_id = str(uuid.uuid4())
    store.insert(
        job_id=job_id,
        owner=ANONYMOUS,
        process_id=kw.pop("process_id", "tsunami2d"),
        scene="{}",
        scene_hash=job_id,
        engine_version="0",
        status=status,
        outputs=["plan", "hdf5"] if status == "successful" else None,
        **kw,
    )
    if size:
        d = jobs_dir / job_id
        d.mkdir(parents=True)
        (d / RESULT_FILE).write_bytes(b"x" * size)
        write_json_atomic(d / MANIFEST, {"outputs": ["plan", "hdf5"]})
    return job_id


def _age(store: JobStore, job_id: str, days: float) -> None:
    """Make the job finished (or, if unfinished, created) ``days`` ago."""
    t = time.time() - days * DAY
    with store._tx() as db:
        db.execute(
            "UPDATE jobs SET finished = CASE WHEN finished IS NULL THEN NULL ELSE ? END, "
            "created = ?, updated = ? WHERE id = ? OR parent = ?",
            (t, t, t, job_id, job_id),
        )


def _settings(tmp_path: pathlib.Path, **kw: Any) -> Settings:
    return Settings(data_dir=tmp_path, numba_threads=1, warm_up=False, **kw)


def test_by_age_finished_units_go_and_nothing_else(tmp_path: pathlib.Path) -> None:
    s = _settings(tmp_path, retention_max_age=7 * DAY, retention_max_bytes=0)
    store, jobs = JobStore(s.db_path), s.jobs_dir
    old_ok = _job(store, jobs, "successful", 100)
    old_failed = _job(store, jobs, "failed", 50)
    young = _job(store, jobs, "successful", 100)
    running = _job(store, jobs, "running", 100)
    queued = _job(store, jobs, "accepted")
    served = _job(store, jobs, "successful", 100)
    sweep = _job(store, jobs, "successful", 10, process_id="tsunami2d-sweep")
    points = [_job(store, jobs, "successful", 10, parent=sweep, point=i) for i in range(2)]
    busy_sweep = _job(store, jobs, "successful", process_id="tsunami2d-sweep")
    busy_point = _job(store, jobs, "running", 10, parent=busy_sweep, point=0)
    for job in (old_ok, old_failed, running, queued, served, sweep, busy_sweep):
        _age(store, job, 30)
    (jobs / "not-a-job").mkdir()  # debris of a crash between the rows and the files
    os.utime(jobs / "not-a-job", (time.time() - 2 * ORPHAN_AGE,) * 2)
    (jobs / "just-made").mkdir()  # a reused result's directory a moment before its row
    leases = Leases()
    assert leases.acquire(served)  # being downloaded

    report = apply_retention(store, s, leases)
    gone = {old_ok, old_failed, sweep, *points}
    assert set(report.removed) == gone
    assert report.removed_by_age == 3 and report.skipped_leased == 1 and report.orphans == 1
    for job in gone:
        assert store.get(job) is None and not (jobs / job).exists()
    for job in (young, running, queued, served, busy_sweep, busy_point):
        assert store.get(job) is not None, job
    assert (jobs / served / RESULT_FILE).is_file() and (jobs / "just-made").is_dir()
    assert report.freed_bytes >= 170 and report.usage_bytes < 1000

    leases.release(served)  # the download has ended: the next pass takes it
    assert served in apply_retention(store, s, leases).removed
    # A job being deleted cannot be leased (its routes answer 404 meanwhile).
    assert leases.begin_delete([young]) and not leases.acquire(young)
    leases.end_delete([young])
    assert leases.acquire(young)


def test_by_quota_the_oldest_go_first_and_shared_files_count_once(tmp_path: pathlib.Path) -> None:
    s = _settings(tmp_path, retention_max_age=0, retention_max_bytes=5000)
    store, jobs = JobStore(s.db_path), s.jobs_dir
    a = _job(store, jobs, "successful", 3000)
    b = _job(store, jobs, "successful", 2000)
    c = _job(store, jobs, "successful", 2000)
    _job(store, jobs, "running", 1000)  # counts, cannot go
    for job, days in ((a, 3), (b, 2), (c, 1)):
        _age(store, job, days)
    # d reused c's result: a hard link, the same bytes on disk.
    d = _job(store, jobs, "successful", reused_from=c)
    (jobs / d).mkdir()
    os.link(jobs / c / RESULT_FILE, jobs / d / RESULT_FILE)
    report = apply_retention(store, s, Leases())
    # 3000 + 2000 + 2000 (c, and d's link to it) + 1000 + manifests: a and b go, the oldest;
    # then 3000 and a bit are left, under 5000 as c's file counts once (twice would be 5000+).
    assert set(report.removed) == {a, b}, report
    assert report.removed_by_quota == 2 and report.usage_bytes <= 5000
    assert store.get(c) is not None and store.get(d) is not None


@pytest.mark.anyio
async def test_the_service_applies_retention_periodically(tmp_path: pathlib.Path) -> None:
    s = _settings(tmp_path, poll_interval=0.05, retention_interval=0.1, retention_max_age=1.5)
    async with running_app(s) as (c, app):
        services = app.state.services
        job = _job(services.store, s.jobs_dir, "successful", 100)
        r = await c.get(f"/jobs/{job}/results/hdf5")
        assert r.status_code == 200 and len(r.content) == 100
        assert services.scheduler.leases.held() == {}  # released once the file was sent
        assert (await c.get(f"/jobs/{job}")).status_code == 200
        with anyio.fail_after(10):
            while (await c.get(f"/jobs/{job}")).status_code != 404:
                await anyio.sleep(0.05)
        assert not (s.jobs_dir / job).exists()
        health = (await c.get("/health")).json()
        assert health["retention"]["removed_jobs"] >= 0 and "usage_bytes" in health["retention"]


@pytest.mark.anyio
async def test_a_streamed_result_stays_leased_until_its_last_byte(tmp_path: pathlib.Path) -> None:
    """The file responses of the results routes hold their lease while they send, so that a
    pass meanwhile leaves the job; and a job being deleted answers 404, not a missing file."""
    from types import SimpleNamespace

    from tsunami2d_service.routes.results import Stored, _serving

    leases = Leases()
    services: Any = SimpleNamespace(scheduler=SimpleNamespace(leases=leases))
    path = tmp_path / "result.h5"
    path.write_bytes(b"x" * 100)
    with _serving(services, "job") as lease:
        response = lease.file(Stored(path, "0" * 64), "application/x-hdf5")
    seen: list[dict[str, int]] = []

    async def send(message: Any) -> None:
        seen.append(leases.held())

    requests = [{"type": "http.request"}]

    async def receive() -> Any:  # the request, then nothing until the response is done
        if requests:
            return requests.pop()
        await anyio.sleep(60)
        return {"type": "http.disconnect"}

    scope = {"type": "http", "method": "GET", "headers": []}
    await response(scope, receive, send)
    assert seen and all(h == {"job": 1} for h in seen)
    assert leases.held() == {}

    s = _settings(tmp_path / "svc")
    async with running_app(s) as (c, app):
        services = app.state.services
        job = _job(services.store, s.jobs_dir, "successful", 100)
        assert services.scheduler.leases.begin_delete([job])
        assert (await c.get(f"/jobs/{job}/results/hdf5")).status_code == 404
        services.scheduler.leases.end_delete([job])
        assert (await c.get(f"/jobs/{job}/results/hdf5")).status_code == 200
