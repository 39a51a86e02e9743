"""The job table, restart recovery, the local executor and the settings."""

from __future__ import annotations

import os
import pathlib
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

import anyio
import pytest
from svc_helpers import BOX, execute, running_app, wait_status

from tsunami2d_service.jobs.executor import LocalExecutor, WorkerDied
from tsunami2d_service.jobs.scheduler import Scheduler
from tsunami2d_service.jobs.store import IdempotencyConflict, JobStore, QueueFull
from tsunami2d_service.outputs import MANIFEST, RESULT_FILE, write_json_atomic
from tsunami2d_service.settings import Settings


def _add(store: JobStore, job_id: str, owner: str = "o", **kw: object) -> None:
    store.insert(
        job_id=job_id,
        owner=owner,
        process_id="tsunami2d",
        scene="{}",
        scene_hash="h",
        engine_version="0",
        **kw,
    )  # type: ignore[arg-type]


def test_store_queue_attempts_and_stale_writes(tmp_path: pathlib.Path) -> None:
    store = JobStore(tmp_path / "jobs.sqlite")
    assert store.journal_mode() == "wal"
    for i in range(3):
        _add(store, f"j{i}")
        time.sleep(0.002)
    claimed = store.claim(2)
    assert [j.id for j in claimed] == ["j0", "j1"]
    assert all(j.status == "running" and j.attempt == 1 for j in claimed)
    assert store.claim(5)[0].id == "j2"
    assert store.claim(1) == []
    assert store.report("j0", 1, 42.5, "half way")
    assert store.get("j0").progress == 42.5  # type: ignore[union-attr]
    assert not store.report("j0", 2, 50, "another attempt")  # not this attempt: refused
    assert store.still_running("j0", 1) and not store.still_running("j0", 2)
    job, before = store.dismiss("j0")  # type: ignore[misc]
    assert before == "running" and job.status == "dismissed"
    assert not store.still_running("j0", 1)  # the worker's cancel flag
    assert not store.report("j0", 1, 60, "late")
    assert not store.finish("j0", 1, "successful", "too late")
    assert store.get("j0").status == "dismissed"  # type: ignore[union-attr]
    assert store.dismiss("nope") is None
    assert store.dismiss("j1", owner="someone else") is None
    assert store.counts()["running"] == 2


def test_store_idempotency_and_queue_limit(tmp_path: pathlib.Path) -> None:
    store = JobStore(tmp_path / "jobs.sqlite")
    _add(store, "a", idempotency_key="k", request_hash="r1")
    with pytest.raises(IdempotencyConflict) as exc:
        _add(store, "b", idempotency_key="k", request_hash="r2")
    assert exc.value.existing.id == "a"
    _add(store, "c", owner="other", idempotency_key="k")
    _add(store, "d", max_unfinished=2)
    with pytest.raises(QueueFull):
        _add(store, "e", max_unfinished=2)
    assert store.count_unfinished("o") == 2


def _settings(tmp_path: pathlib.Path, **kw: object) -> Settings:
    return Settings(data_dir=tmp_path, numba_threads=1, **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("policy", ["rerun", "fail"])
def test_recovery_after_restart(tmp_path: pathlib.Path, policy: str) -> None:
    s = _settings(tmp_path, restart_policy=policy, max_attempts=2)
    store = JobStore(s.db_path)
    for name in ("first", "second", "done", "queued", "gone"):
        _add(store, name)
        time.sleep(0.002)
    store.claim(3)  # first, second, done are running (attempt 1)
    store.requeue("second", "x")  # "second" had an interrupted attempt already
    assert [j.id for j in store.claim(1)] == ["second"]  # attempt 2
    done_dir = s.jobs_dir / "done"
    done_dir.mkdir(parents=True)
    (done_dir / RESULT_FILE).write_bytes(b"h5")
    write_json_atomic(done_dir / MANIFEST, {"outputs": ["plan", "hdf5"]})
    store.dismiss("gone")
    (s.jobs_dir / "gone").mkdir()
    half = s.jobs_dir / "first"
    half.mkdir()
    (half / "result.h5.partial").write_bytes(b"partial")

    counts = Scheduler(s, JobStore(s.db_path), executor=None).recover()  # type: ignore[arg-type]
    get = store.get
    assert get("done").status == "successful"  # type: ignore[union-attr]
    assert get("done").outputs == ["plan", "hdf5"]  # type: ignore[union-attr]
    assert not (s.jobs_dir / "gone").exists()
    if policy == "rerun":
        assert get("first").status == "accepted"  # type: ignore[union-attr]
        assert "interrupted by restart" in get("first").message  # type: ignore[union-attr]
        assert not half.exists()
        second = get("second")
        assert second.status == "failed" and "attempt 2 of 2" in second.message  # type: ignore[union-attr]
        assert counts == {"successful": 1, "requeued": 1, "failed": 1, "cleaned": 1}
    else:
        for name in ("first", "second"):
            job = get(name)
            assert job.status == "failed"  # type: ignore[union-attr]
            assert job.message == "failed: interrupted by restart"  # type: ignore[union-attr]
    assert get("queued").status == "accepted"  # type: ignore[union-attr]


def _pid() -> int:
    return os.getpid()


def _die() -> None:
    os._exit(3)


def _sleep(seconds: float) -> str:
    time.sleep(seconds)
    return "slept"


def _boom() -> None:
    raise ValueError("boom")


def test_local_executor_runs_replaces_dead_workers_and_kills(tmp_path: pathlib.Path) -> None:
    ex = LocalExecutor(1, threads=1, warm_up=False)
    try:
        assert ex.wait_ready(120)
        pid = ex.submit(_pid).result(60)
        assert pid != os.getpid()
        with pytest.raises(ValueError, match="boom"):
            ex.submit(_boom).result(60)
        queued = [ex.submit(_pid) for _ in range(3)]  # one worker: they wait their turn
        assert {f.result(60) for f in queued} == {pid}
        with pytest.raises(WorkerDied):
            ex.submit(_die).result(60)
        new_pid = ex.submit(_pid).result(120)  # a fresh worker replaced the dead one
        assert new_pid != pid
        slow: Future[str] = ex.submit(_sleep, 60)
        deadline = time.monotonic() + 30
        while ex.health()["busy"] != 1:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        assert ex.kill(slow)
        with pytest.raises(WorkerDied):
            slow.result(30)
        assert ex.submit(_pid).result(120) not in (pid, new_pid)
        health = ex.health()
        assert health["configured"] == 1 and health["alive"] == 1
        assert health["processes"][0]["numba_threads"] == 1
    finally:
        ex.shutdown(wait=False, cancel_futures=True)
    with pytest.raises(RuntimeError):
        ex.submit(_pid)


def test_settings_from_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: pathlib.Path) -> None:
    monkeypatch.setenv("TSUNAMI2D_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("TSUNAMI2D_WORKERS", "2")
    monkeypatch.setenv("TSUNAMI2D_API_KEYS", "alpha, beta ,")
    monkeypatch.setenv("TSUNAMI2D_MAX_DISCS", "123")
    monkeypatch.delenv("TSUNAMI2D_NUMBA_THREADS", raising=False)
    s = Settings()
    assert s.data_dir == tmp_path and s.workers == 2 and s.max_discs == 123
    assert [k.get_secret_value() for k in s.api_keys] == ["alpha", "beta"]
    assert "alpha" not in repr(s)
    assert s.threads_per_worker == max(1, len(os.sched_getaffinity(0)) // 2)
    owners = s.key_owners()
    assert owners["alpha"] != owners["beta"] and owners["alpha"].startswith("key-")


class _StubbornExecutor(Executor):
    """Never runs anything: its futures end only when killed (a run that ignores its flag)."""

    def __init__(self, die: bool = False) -> None:
        self.futures: list[Future[Any]] = []
        self.killed: list[Future[Any]] = []
        self.die = die

    def capacity(self) -> int:
        return 1

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        f: Future[Any] = Future()
        f.set_running_or_notify_cancel()
        if self.die:
            f.set_exception(WorkerDied("worker 0 ended with exit code -11"))
        self.futures.append(f)
        return f

    def kill(self, future: Future[Any]) -> bool:
        self.killed.append(future)
        future.set_exception(WorkerDied("killed"))
        return True

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass


@pytest.mark.anyio
async def test_a_run_that_ignores_its_cancel_flag_is_killed(tmp_path: pathlib.Path) -> None:
    s = _settings(tmp_path, warm_up=False, poll_interval=0.05, cancel_grace=0.3)
    ex = _StubbornExecutor()
    async with running_app(s, ex) as (c, _):
        job = (await c.post("/processes/tsunami2d/execution", json=execute(BOX))).json()
        await wait_status(c, job["jobID"], ("running",))
        (s.jobs_dir / job["jobID"]).mkdir(parents=True)  # as if the worker had started
        await c.delete(f"/jobs/{job['jobID']}")
        with anyio.fail_after(10):
            while not ex.killed:
                await anyio.sleep(0.05)
        with anyio.fail_after(5):
            while (s.jobs_dir / job["jobID"]).exists():
                await anyio.sleep(0.05)
        doc = (await c.get(f"/jobs/{job['jobID']}")).json()
        assert doc["status"] == "dismissed" and "stopped" in doc["message"]


@pytest.mark.anyio
async def test_a_worker_that_dies_fails_its_job(tmp_path: pathlib.Path) -> None:
    s = _settings(tmp_path, warm_up=False, poll_interval=0.05)
    async with running_app(s, _StubbornExecutor(die=True)) as (c, _):
        job = (await c.post("/processes/tsunami2d/execution", json=execute(BOX))).json()
        doc = await wait_status(c, job["jobID"], ("failed",))
        assert "worker stopped unexpectedly" in doc["message"]
        assert doc["exception"]["title"] == "Worker failed"


class _Dismissed:
    """A channel whose job was dismissed: every report answers 'stop'."""

    def report(self, progress: float, message: str) -> bool:
        self.message = message
        return False

    def running(self) -> bool:
        return False


def test_a_job_dismissed_while_its_fluid_fill_settles_stops_there(tmp_path: pathlib.Path) -> None:
    """The fill's settling reports progress as phase 'fill' (before the model exists, so the
    engine polls no cancel flag yet): a dismissed job stops at the first report, with a
    message that says what it was doing."""
    from tsunami2d.core.progress import Progress
    from tsunami2d_service.jobs.worker import Stopped, Task, _Monitor

    task = Task("j", 1, "{}", str(tmp_path), str(tmp_path / "db"), progress_interval=0.0)
    monitor = _Monitor(task, _Dismissed())
    with pytest.raises(Stopped, match="during fill"):
        monitor.progress(Progress("fill", 0.1, 30.0, 100, 0.2, 0.001))
    assert "settling the water fill" in monitor.channel.message


def test_a_dead_worker_s_job_is_run_again_while_attempts_are_left(tmp_path: pathlib.Path) -> None:
    """A worker killed under a job (kill -9, out of memory) used to fail it for good at attempt
    1 of 2; now the job is queued again, saying which attempt died, and fails with a clear
    diagnosis only once its attempts are used up. A dismissed job is not brought back."""
    from concurrent.futures import Future

    from tsunami2d_service.jobs.scheduler import _Run

    s = _settings(tmp_path, restart_policy="rerun", max_attempts=2)
    store = JobStore(s.db_path)
    sched = Scheduler(s, store, executor=None)  # type: ignore[arg-type]
    _add(store, "job")
    _add(store, "gone")

    def died(job_id: str, attempt: int) -> None:
        f: Future[object] = Future()
        f.set_exception(WorkerDied("the worker process ended with exit code -9"))
        sched._record(_Run(job_id, attempt, f), f)

    store.claim(2)  # both running, attempt 1
    died("job", 1)
    job = store.get("job")
    assert job is not None and job.status == "accepted", job
    assert "attempt 1 of 2" in job.message and "exit code -9" in job.message
    [again] = store.claim(1)
    assert again.id == "job" and again.attempt == 2
    died("job", 2)
    job = store.get("job")
    assert job is not None and job.status == "failed"
    assert "attempt 2 of 2, none left" in job.message
    store.dismiss("gone")
    died("gone", 1)
    gone = store.get("gone")
    assert gone is not None and gone.status == "dismissed"
