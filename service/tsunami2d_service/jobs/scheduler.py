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
  table and plot are written (:mod:`tsunami2d_service.sweep`) and the sweep is finished.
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
from ..settings import Settings
from .executor import WorkerDied
from .store import RUN_PROCESS, Job, JobStore
from .worker import Outcome, Task, run_task

log = logging.getLogger(__name__)

RESTART_MESSAGE = "interrupted by restart"


@dataclass
class _Run:
    job_id: str
    attempt: int
    future: Future[Any]
    dismissed_seen: float | None = None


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
        self._watch_dismissed()
        self._settle_sweeps()
        free = self.capacity - self.active()
        if free <= 0 or self._stopping.is_set():
            return
        for job in self.store.claim(free):
            self._submit(job)

    def _submit(self, job: Job) -> None:
        s = self.settings
        task = Task(
            job_id=job.id,
            attempt=job.attempt,
            scene=job.scene,
            job_dir=str(self.job_dir(job.id)),
            db_path=str(s.db_path),
            progress_interval=s.progress_interval,
            cancel_poll_interval=s.cancel_poll_interval,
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
        run = _Run(job.id, job.attempt, future)
        with self._lock:
            self._runs[job.id] = run
        future.add_done_callback(functools.partial(self._done, run))

    def _watch_dismissed(self) -> None:
        with self._lock:
            runs = list(self._runs.values())
        now = time.monotonic()
        for run in runs:
            job = self.store.get(run.job_id)
            if job is None or job.status == "running" and job.attempt == run.attempt:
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
        if outcome.status == "dismissed":
            remove_results(job_dir)
        if not recorded:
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
