"""The dispatch loop: queued rows of the job table -> executor -> outcome back into the table.

A single background thread (started and stopped by the app's lifespan):

* at start-up, recovers the jobs a previous instance left ``running``: a job whose result
  directory is complete (its manifest is there) becomes ``successful``; otherwise, with
  ``restart_policy = "rerun"`` and attempts left, it is queued again; else it is ``failed``
  with the reason "interrupted by restart". Leftover directories of dismissed jobs are removed.
* claims as many ``accepted`` jobs as the executor has free slots (oldest first) and submits
  :func:`~tsunami2d_service.jobs.worker.run_task` for each; it wakes when a job is submitted
  (:meth:`Scheduler.wake`), when a run ends, and every ``poll_interval`` seconds;
* records each outcome (only if the row is still that attempt, ``running``); a job dismissed
  while running has its directory removed once its worker has stopped; a dismissed run that
  does not stop within ``cancel_grace`` seconds is killed if the executor can do that;
* on shutdown, stops the executor without recording anything: the jobs it was running stay
  ``running`` in the table and are recovered by the next start;
* with an executor that offers ``submit_task(Task)`` (the Dask executor) uses it instead of
  ``submit(run_task, task)``, tells it of a dismissed run (``cancel_run``), and puts a job back
  in the queue when its run was lost with the executor's connection (an exception with
  ``requeue = True``), so that it is resubmitted;
* settles sweeps (rows of the process ``tsunami2d-sweep``, never run themselves): their
  progress is the mean of their points'; once every point has finished, the sweep's summary
  table and plot are written (:mod:`tsunami2d_service.sweep`) and the sweep is finished;
* backs up the worker's own wall-time limit: a run still going ``cancel_grace`` seconds past
  ``wall_time_limit`` (counted from its submission) is failed with that diagnosis and its
  worker killed, if the executor can;
* every ``retention_interval`` seconds deletes old finished jobs (:mod:`..retention`).
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..outputs import complete_outputs, remove_results
from ..retention import Leases, Report, apply_retention
from ..settings import Settings
from .executor import WorkerDied
from .store import RUN_PROCESS, Job, JobStore
from .worker import WALL_TIME_FIX, Outcome, Task, run_task

log = logging.getLogger(__name__)

RESTART_MESSAGE = "interrupted by restart"


@dataclass
class _Run:
    job_id: str
    attempt: int
    future: Future[Any]
    dismissed_seen: float | None = None
    submitted: float = 0.0  # time.monotonic() when handed to the executor


class Scheduler:
    """Feeds the executor from the job table (see the module docstring)."""

    def __init__(self, settings: Settings, store: JobStore, executor: Executor) -> None:
        self.settings = settings
        self.store = store
        self.executor = executor
        self._runs: dict[str, _Run] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self.started_at = time.time()
        self.recovered: dict[str, int] = {}
        self.leases = Leases()  # results being read: retention leaves them
        self.retention: Report | None = None  # the last retention pass
        self._last_retention = -float("inf")
        self._bases: dict[str, Any] = {}  # sweep id -> base scene dict (job_scene's cache)

    # -- life cycle ---------------------------------------------------------------------------
    def start(self) -> None:
        self.recovered = self.recover()
        self._thread = threading.Thread(target=self._loop, name="scheduler", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(10.0)
        try:
            self.executor.shutdown(wait=False, cancel_futures=True)
        except TypeError:  # an executor without cancel_futures
            self.executor.shutdown(wait=False)

    def wake(self) -> None:
        self._wake.set()

    def job_dir(self, job_id: str) -> Path:
        return self.settings.jobs_dir / job_id

    @property
    def capacity(self) -> int:
        cap = getattr(self.executor, "capacity", None)
        return int(cap()) if callable(cap) else self.settings.workers

    def active(self) -> int:
        with self._lock:
            return len(self._runs)

    # -- recovery -----------------------------------------------------------------------------
    def recover(self) -> dict[str, int]:
        """Settle the jobs a previous instance left running; returns counts per action."""
        counts = {"successful": 0, "requeued": 0, "failed": 0, "cleaned": 0}
        s = self.settings
        for job in self.store.by_status("running"):
            if job.process_id != RUN_PROCESS:
                continue  # a sweep: settled from its points by the loop
            outputs = complete_outputs(self.job_dir(job.id))
            if outputs is not None:
                if self.store.mark_successful(
                    job.id,
                    "finished (its result was complete when the service restarted)",
                    outputs,
                ):
                    counts["successful"] += 1
                continue
            if s.restart_policy == "rerun" and job.attempt < s.max_attempts:
                remove_results(self.job_dir(job.id))
                if self.store.requeue(
                    job.id,
                    f"queued again: {RESTART_MESSAGE} (attempt {job.attempt} of "
                    f"{s.max_attempts} was interrupted)",
                ):
                    counts["requeued"] += 1
            else:
                why = (
                    f"{RESTART_MESSAGE}"
                    if s.restart_policy == "fail"
                    else f"{RESTART_MESSAGE} (attempt {job.attempt} of {s.max_attempts})"
                )
                if self.store.fail(
                    job.id,
                    f"failed: {why}",
                    {"title": "Interrupted by restart", "detail": why},
                ):
                    counts["failed"] += 1
        for job in self.store.by_status("dismissed"):
            d = self.job_dir(job.id)
            if d.exists():
                remove_results(d)
                counts["cleaned"] += 1
        if any(counts.values()):
            log.info("recovered jobs after restart: %s", counts)
        return counts

    # -- the loop -----------------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stopping.is_set():
            try:
                self._tick()
            except Exception:  # keep scheduling whatever one tick hit
                log.exception("scheduler tick failed")
                time.sleep(1.0)
            self._wake.wait(self.settings.poll_interval)
            self._wake.clear()

    def _tick(self) -> None:
        self._watch_runs()
        self._settle_sweeps()
        self._retain()
        free = self.capacity - self.active()
        if free <= 0 or self._stopping.is_set():
            return
        for job in self.store.claim(free):
            self._submit(job)

    def _submit(self, job: Job) -> None:
        from ..sweep import job_scene

        s = self.settings
        scene = job_scene(self.store, job, self._bases)
        if scene is None:  # a sweep point whose sweep's row is gone: nothing to run
            self.store.finish(
                job.id,
                job.attempt,
                "failed",
                "failed: its sweep (and so its base scene) no longer exists",
                error={"title": "Sweep gone", "detail": "the sweep's base scene is gone"},
            )
            return
        task = Task(
            job_id=job.id,
            attempt=job.attempt,
            scene=scene,
            job_dir=str(self.job_dir(job.id)),
            db_path=str(s.db_path),
            progress_interval=s.progress_interval,
            cancel_poll_interval=s.cancel_poll_interval,
            wall_time_limit=s.wall_time_limit,
        )
        try:
            submit_task = getattr(self.executor, "submit_task", None)
            if callable(submit_task):
                future = submit_task(task)
            else:
                future = self.executor.submit(run_task, task)
        except Exception as exc:
            log.exception("could not submit job %s", job.id)
            self.store.finish(job.id, job.attempt, "accepted", f"queued (submit failed: {exc})")
            return
        run = _Run(job.id, job.attempt, future, submitted=time.monotonic())
        with self._lock:
            self._runs[job.id] = run
        future.add_done_callback(functools.partial(self._done, run))

    def _watch_runs(self) -> None:
        with self._lock:
            runs = list(self._runs.values())
        now = time.monotonic()
        for run in runs:
            job = self.store.get(run.job_id)
            if job is None or job.status == "running" and job.attempt == run.attempt:
                if job is not None and self._past_limit(run, now):
                    self._stop_overdue(run, now)
                continue
            if run.dismissed_seen is None:
                run.dismissed_seen = now
                cancel = getattr(self.executor, "cancel_run", None)
                if callable(cancel):  # an executor whose runs cannot read the job table
                    cancel(run.job_id, run.attempt)
            elif now - run.dismissed_seen > self.settings.cancel_grace:
                kill = getattr(self.executor, "kill", None)
                if callable(kill) and kill(run.future):
                    log.warning("job %s ignored its cancel flag; its worker was killed", run.job_id)
                run.dismissed_seen = now  # try again after another grace period

    def _past_limit(self, run: _Run, now: float) -> bool:
        """A run the worker should have stopped at its wall-time limit by now."""
        s = self.settings
        return now - run.submitted > s.wall_time_limit + s.cancel_grace

    def _stop_overdue(self, run: _Run, now: float) -> None:
        """Fail a run that went on past its wall-time limit (the worker did not stop it: a
        long stretch without a progress report, or a worker that cannot reach the job table)
        and kill its worker; the files it wrote stay."""
        limit = self.settings.wall_time_limit
        elapsed = now - run.submitted
        why = (
            f"the run exceeded the wall-time limit of {limit:g} s (TSUNAMI2D_WALL_TIME_LIMIT) "
            f"and did not stop by itself; it was stopped after {elapsed:.0f} s"
        )
        if not self.store.finish(
            run.job_id,
            run.attempt,
            "failed",
            f"failed: {why}",
            error={
                "title": "Wall-time limit exceeded",
                "detail": why,
                "kind": "WallTimeLimit",
                "diagnosis": {
                    "quantity": "wall time",
                    "value": elapsed,
                    "limit": limit,
                    "unit": "s",
                    "fix": WALL_TIME_FIX,
                },  # fmt: skip
            },
        ):
            return
        log.warning("job %s: %s", run.job_id, why)
        run.dismissed_seen = now  # from here on it is stopped as a dismissed run would be
        cancel = getattr(self.executor, "cancel_run", None)
        if callable(cancel):
            cancel(run.job_id, run.attempt)
        kill = getattr(self.executor, "kill", None)
        if callable(kill):
            kill(run.future)

    def _retain(self) -> None:
        """A retention pass when ``retention_interval`` has passed since the last."""
        now = time.monotonic()
        if now - self._last_retention < self.settings.retention_interval:
            return
        self._last_retention = now
        try:
            self.retention = apply_retention(self.store, self.settings, self.leases)
        except Exception:  # retention must never stop the scheduling
            log.exception("retention pass failed")

    def _done(self, run: _Run, future: Future[Any]) -> None:
        with self._lock:
            self._runs.pop(run.job_id, None)
        try:
            self._record(run, future)
        except Exception:
            log.exception("recording the outcome of job %s failed", run.job_id)
        self._wake.set()

    def _record(self, run: _Run, future: Future[Any]) -> None:
        if self._stopping.is_set():
            return  # shutting down: the row stays running and is recovered at the next start
        if future.cancelled():
            outcome = Outcome(
                "failed",
                "failed: the run was cancelled by the executor",
                {"title": "Run cancelled", "detail": "cancelled by the executor"},
            )
        elif getattr(future.exception(), "requeue", False):
            exc = future.exception()
            if self.store.requeue(run.job_id, f"queued again: {exc}"):
                log.warning("job %s queued again: %s", run.job_id, exc)
            remove_results(self.job_dir(run.job_id))
            return
        elif isinstance(future.exception(), WorkerDied) and self._retry(run, future.exception()):
            return
        elif future.exception() is not None:
            exc = future.exception()
            tries = ""
            if isinstance(exc, WorkerDied):  # a crash or a kill (out of memory) with no retry left
                tries = f"; attempt {run.attempt} of {self.settings.max_attempts}, none left"
            outcome = Outcome(
                "failed",
                f"failed: the worker stopped unexpectedly ({type(exc).__name__}: {exc}){tries}",
                {"title": "Worker failed", "detail": f"{type(exc).__name__}: {exc}{tries}"},
            )
        else:
            outcome = future.result()
        job_dir = self.job_dir(run.job_id)
        recorded = self.store.finish(
            run.job_id,
            run.attempt,
            outcome.status,
            outcome.message,
            error=outcome.error,
            outputs=outcome.outputs,
        )
        if recorded and outcome.status == "dismissed":
            remove_results(job_dir)
        elif not recorded:
            # Only a dismissed job loses its files: one failed meanwhile (stopped at its
            # wall-time limit by _stop_overdue) keeps what its run wrote.
            job = self.store.get(run.job_id)
            if job is not None and job.status == "dismissed":
                remove_results(job_dir)
                self.store.set_message(run.job_id, "dismissed; the run was stopped")

    def _retry(self, run: _Run, exc: BaseException | None) -> bool:
        """Queue a job again whose worker died (killed, out of memory, crashed) while attempts
        are left, as a restart would; True if it was. A dismissed job is not running any more,
        so it is not queued again."""
        s = self.settings
        if s.restart_policy != "rerun" or run.attempt >= s.max_attempts:
            return False
        if not self.store.requeue(
            run.job_id,
            f"queued again: the worker died ({exc}) during attempt {run.attempt} of "
            f"{s.max_attempts}",
        ):
            return False
        log.warning("job %s queued again: its worker died (%s)", run.job_id, exc)
        remove_results(self.job_dir(run.job_id))
        return True

    # -- sweeps -------------------------------------------------------------------------------
    def _settle_sweeps(self) -> None:
        from ..sweep import SWEEP_PROCESS_ID, settle

        for sweep in self.store.by_status("running", SWEEP_PROCESS_ID):
            try:
                settle(self.store, sweep, self.settings.jobs_dir)
            except Exception:  # one broken sweep must not stop the others
                log.exception("settling sweep %s failed", sweep.id)
