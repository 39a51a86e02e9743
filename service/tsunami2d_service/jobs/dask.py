"""Running the service's jobs on a Dask distributed cluster (``TSUNAMI2D_EXECUTOR=dask://H:P``).

Nothing here distributes work by itself: :class:`DaskExecutor` is a thin adapter from the
scheduler's executor interface to a ``distributed.Client`` connected to a running ``dask
scheduler``. The job table (SQLite, in the service) stays the queue and the truth; Dask only
ever holds the jobs that can run now (the service claims as many as the cluster has worker
threads).

* **Task keys are job IDs**: ``client.submit(run_dask_task, task, key=job_id, pure=False)``.
* **Results are returned, not shared**: the worker runs the engine into a temporary directory
  of its own, writes the JSON summaries there (the same :func:`~..outputs.write_outputs` as the
  local pool) and returns every file as bytes; the service writes them into
  ``data_dir/jobs/<jobID>/`` (manifest last, then one rename). Workers need no shared
  filesystem and never open the job table; the price is that each result crosses the network
  once and sits in a worker's memory until the service has fetched it (see docs/dask.md).
* **Progress** comes back while the task runs as Dask worker events (``Worker.log_event`` on
  the topic :data:`PROGRESS_TOPIC`, pushed by the scheduler to the service's client through
  ``Client.subscribe_topic``); a service thread writes them to the job's row.
* **Cancellation** is cooperative: a ``distributed.Event`` named after the job and attempt is
  the cancel flag. The service sets it when the row is no longer that running attempt (a
  DELETE); the run reads it every ``cancel_poll_interval`` and stops within a chunk of steps.
  A run that ignores it for ``cancel_grace`` seconds has its worker restarted.
* **A lost worker**: Dask reschedules the tasks of a worker that died on another worker (up to
  ``distributed.scheduler.allowed-failures`` deaths, then ``KilledWorker``, which fails the job
  with that reason).
* **A lost scheduler**: the client cancels every future with the reason
  ``scheduler-connection-lost``; those runs fail with :class:`RunLost`, which the scheduler
  answers by putting the job back in the queue (the table is the truth), and they are
  resubmitted once a scheduler answers again (the client reconnects by itself, or a new one
  is made).
"""

from __future__ import annotations

import logging
import os
import queue
import shutil
import tempfile
import threading
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..outputs import MANIFEST
from .store import JobStore
from .worker import Outcome, Task, run_attempt

log = logging.getLogger(__name__)

#: The worker-event topic that carries progress from the runs to the service.
PROGRESS_TOPIC = "tsunami2d-progress"
PLUGIN_NAME = "tsunami2d-setup"

#: Environment a worker gets (unless set already) before Numba is imported in it.
WORKER_ENV = {"NUMBA_THREADING_LAYER": "omp", "OMP_WAIT_POLICY": "PASSIVE"}


class RunLost(RuntimeError):
    """The run's future was lost with the connection to the Dask scheduler: not the job's
    fault; the scheduler puts the job back in the queue instead of failing it."""

    requeue = True


def cancel_event_name(job_id: str, attempt: int) -> str:
    """The name of the ``distributed.Event`` that is the cancel flag of one attempt."""
    return f"tsunami2d-cancel-{job_id}-{attempt}"


def dask_address(executor: str) -> str:
    """``dask://HOST:PORT`` (the setting) -> ``tcp://HOST:PORT`` (what Dask connects to);
    ``tcp://``, ``tls://`` and ``inproc://`` addresses pass through."""
    if executor.startswith("dask://"):
        return "tcp://" + executor[len("dask://") :]
    return executor


# -- worker side ----------------------------------------------------------------------------------


try:  # the plugin base class, when distributed is installed (it is on every Dask worker)
    from distributed import WorkerPlugin as _PluginBase
except ImportError:  # pragma: no cover - the local path needs no Dask
    _PluginBase = object  # type: ignore[assignment,misc]


class Tsunami2DWorkerSetup(_PluginBase):  # type: ignore[misc,valid-type]
    """Worker plugin: the Numba/OpenMP environment of a simulation worker, set before the
    engine (and Numba) is imported in that worker. ``OMP_WAIT_POLICY`` is read when the OpenMP
    runtime starts, so it only takes effect if nothing imported Numba earlier; start workers
    with these variables in their environment to be sure (docs/dask.md)."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = dict(env)

    def setup(self, worker: Any) -> None:
        for key, value in self.env.items():
            os.environ.setdefault(key, value)


class DaskChannel:
    """Progress and cancel flag of one attempt on a Dask worker (no job table here)."""

    def __init__(self, task: Task) -> None:
        from distributed import Event, get_worker

        self.task = task
        self.worker = get_worker()
        self.event = Event(cancel_event_name(task.job_id, task.attempt))
        self.address = str(self.worker.address)

    def report(self, progress: float, message: str) -> bool:
        """Send progress (a worker event); False once the run must stop."""
        try:
            self.worker.log_event(
                PROGRESS_TOPIC,
                {
                    "job": self.task.job_id,
                    "attempt": self.task.attempt,
                    "progress": float(progress),
                    "message": message,
                    "worker": self.address,
                },
            )
        except Exception:  # the scheduler is gone: nobody will take the result
            return False
        return self.running()

    def running(self) -> bool:
        """False once the cancel flag is set, or the scheduler cannot be asked (a run whose
        scheduler is gone has no one to deliver its result to)."""
        try:
            return not self.event.is_set()
        except Exception:
            return False


@dataclass(frozen=True)
class DaskResult:
    """What a Dask run returns: the outcome and, if successful, the result files' bytes."""

    outcome: Outcome
    files: dict[str, bytes] = field(default_factory=dict)
    worker: str = ""
    seconds: float = 0.0
    job_id: str = ""
    attempt: int = 0


def run_dask_task(task: Task, numba_threads: int | None = None) -> DaskResult:
    """Body of a Dask task: one attempt of a job, run in a temporary directory of the worker;
    returns the outcome and the result files (bytes) for the service to store. Never raises
    for a failed run."""
    t0 = time.perf_counter()
    for key, value in WORKER_ENV.items():
        os.environ.setdefault(key, value)
    import numba

    if numba_threads is not None:
        # Numba's thread count is per calling thread: set it in this task's thread.
        most = int(getattr(numba.config, "NUMBA_NUM_THREADS", numba_threads))
        numba.set_num_threads(max(1, min(numba_threads, most)))
    channel = DaskChannel(task)
    tmp = Path(tempfile.mkdtemp(prefix=f"tsunami2d-{task.job_id}-"))
    try:
        outcome = run_attempt(task, tmp / "run", channel)
        files: dict[str, bytes] = {}
        if outcome.status == "successful":
            run_dir = tmp / "run"
            for p in sorted(run_dir.iterdir()):
                if p.is_file() and not p.name.startswith("."):
                    files[p.name] = p.read_bytes()
        return DaskResult(
            outcome, files, channel.address, time.perf_counter() - t0, task.job_id, task.attempt
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def warm_dask_worker(numba_threads: int | None = None) -> float:
    """Body of a warm-up task: compile (or load from the cache) every kernel by running two
    tiny scenes on this worker; seconds it took."""
    for key, value in WORKER_ENV.items():
        os.environ.setdefault(key, value)
    import numba

    from .worker import warm_up

    if numba_threads is not None:
        most = int(getattr(numba.config, "NUMBA_NUM_THREADS", numba_threads))
        numba.set_num_threads(max(1, min(numba_threads, most)))
    return warm_up()


# -- service side ---------------------------------------------------------------------------------


def store_files(job_dir: Path, files: dict[str, bytes]) -> None:
    """Write a run's returned files as ``job_dir`` (staged next to it, manifest last, fsynced,
    then one rename): a reader sees no directory or a complete one."""
    stage = job_dir.with_name(f".{job_dir.name}.incoming")
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir(parents=True)
    try:
        for name in [n for n in files if n != MANIFEST] + ([MANIFEST] if MANIFEST in files else []):
            if "/" in name or name.startswith("."):
                continue  # the worker's names, but a path is never built from them blindly
            with open(stage / name, "wb") as fh:
                fh.write(files[name])
                fh.flush()
                os.fsync(fh.fileno())
        shutil.rmtree(job_dir, ignore_errors=True)
        os.replace(stage, job_dir)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


@dataclass
class _Submitted:
    task: Task
    dask_future: Any
    future: Future[Any]
    cancelled_by_us: bool = False
    submitted: float = field(default_factory=time.monotonic)
    missing_since: float | None = None


class DaskExecutor(Executor):
    """The scheduler's executor on a Dask cluster (see the module docstring).

    ``address``: the Dask scheduler (``dask://HOST:PORT`` or ``tcp://HOST:PORT``);
    ``db_path``: the job table, for the progress the runs send; ``numba_threads``: Numba
    threads per run (None: the worker's default, ``NUMBA_NUM_THREADS``); ``connect_timeout``:
    seconds to wait for the scheduler at start-up (the service starts anyway and keeps
    trying: until a scheduler answers, its capacity is 0 and jobs stay queued).
    """

    def __init__(
        self,
        address: str,
        db_path: str | Path,
        *,
        numba_threads: int | None = None,
        connect_timeout: float = 10.0,
        monitor_interval: float = 1.0,
        warm_up: bool = True,
    ) -> None:
        self.address = dask_address(address)
        self.warm = warm_up
        # Set once one worker has warmed the JIT cache: until then no job is dispatched, so a
        # cold cache is compiled by one process only (concurrent compiles into one cache=True
        # directory can corrupt it, numba issues 4807 and 10128); the others then load it.
        self._warmed = threading.Event()
        if not warm_up:
            self._warmed.set()
        self.warm_up_seconds: float | None = None
        self.db_path = str(db_path)
        self.numba_threads = numba_threads
        self.connect_timeout = connect_timeout
        self.monitor_interval = monitor_interval
        self._lock = threading.RLock()
        self._runs: dict[str, _Submitted] = {}
        self._client: Any = None
        self._scheduler_id: str | None = None
        self._workers: dict[str, dict[str, Any]] = {}
        self._shutdown = threading.Event()
        self._events: queue.Queue[dict[str, Any] | None] = queue.Queue()
        self._fetch = ThreadPoolExecutor(2, thread_name_prefix="dask-results")
        self.reconnects = 0
        self._connect()
        self._progress_thread = threading.Thread(
            target=self._progress_loop, name="dask-progress", daemon=True
        )
        self._progress_thread.start()
        self._monitor_thread = threading.Thread(
            target=self._monitor_loop, name="dask-monitor", daemon=True
        )
        self._monitor_thread.start()

    # -- connection -----------------------------------------------------------------------------
    def _connect(self) -> None:
        """Connect (or reconnect) to the scheduler; errors are logged, not raised."""
        try:
            from distributed import Client
        except ImportError as exc:  # a clear message instead of a bare import error
            raise RuntimeError(
                "TSUNAMI2D_EXECUTOR names a Dask scheduler but dask.distributed is not "
                "installed: pip install 'tsunami2d[dask]'"
            ) from exc

        try:
            client = Client(
                self.address,
                timeout=self.connect_timeout,
                set_as_default=False,
                name="tsunami2d-service",
            )
        except Exception as exc:
            log.warning("Dask scheduler %s not reachable yet: %s", self.address, exc)
            return
        with self._lock:
            old, self._client = self._client, client
        if old is not None:
            try:
                old.close(timeout=2)
            except Exception:
                pass
        self._on_new_scheduler(client)

    def _on_new_scheduler(self, client: Any) -> None:
        """What a new scheduler (or a restarted one) needs from us: the worker plugin and the
        subscription to the progress events (both live in the scheduler)."""
        try:
            info = client.scheduler_info(n_workers=-1)
        except TypeError:  # older distributed: no n_workers
            info = client.scheduler_info()
        self._scheduler_id = str(info.get("id"))
        self._workers = dict(info.get("workers", {}))
        env = dict(WORKER_ENV)
        if self.numba_threads is not None:
            env["NUMBA_NUM_THREADS"] = str(self.numba_threads)
        client.register_plugin(Tsunami2DWorkerSetup(env), name=PLUGIN_NAME)
        client.subscribe_topic(PROGRESS_TOPIC, self._on_event)
        log.info(
            "connected to the Dask scheduler %s (%d workers)", self.address, len(self._workers)
        )
        if not self._warmed.is_set():
            threading.Thread(
                target=self._warm_up, args=(client,), name="dask-warm-up", daemon=True
            ).start()

    def _warm_up(self, client: Any) -> None:
        """Warm one worker alone (it compiles a cold cache), then the others (they load it)."""
        try:
            while not self._shutdown.is_set() and not self._workers:
                time.sleep(0.2)  # no worker yet
            first, *others = sorted(self._workers)
            f = client.submit(
                warm_dask_worker,
                self.numba_threads,
                workers=[first],
                pure=False,
                key=f"tsunami2d-warm-up-{first}",
            )
            self.warm_up_seconds = float(f.result(timeout=900))
            log.info("Dask worker %s warmed up in %.1f s", first, self.warm_up_seconds)
            self._warmed.set()
            rest = [
                client.submit(
                    warm_dask_worker,
                    self.numba_threads,
                    workers=[w],
                    pure=False,
                    key=f"tsunami2d-warm-up-{w}",
                )
                for w in others
            ]
            for f in rest:
                f.result(timeout=900)
        except Exception as exc:  # warming is an optimisation: never block the jobs for it
            log.warning("warming up the Dask workers failed: %s", exc)
            self._warmed.set()

    def _monitor_loop(self) -> None:
        """Keep the worker list fresh, notice a new scheduler, reconnect a closed client."""
        while not self._shutdown.wait(self.monitor_interval):
            try:
                self._monitor_once()
            except Exception as exc:  # never let the monitor die
                log.debug("dask monitor: %s", exc)

    def _monitor_once(self) -> None:
        client = self._client
        if client is None or client.status in ("closed", "closing", "failed"):
            self.reconnects += 1
            self._connect()
            return
        if client.status != "running":
            self._workers = {}  # reconnecting: no capacity meanwhile
            return
        info = client.scheduler_info()
        self._workers = dict(info.get("workers", {}))
        if str(info.get("id")) != self._scheduler_id:
            self.reconnects += 1
            self._on_new_scheduler(client)
        self._check_lost(client)

    #: Seconds a run's task may be unknown to the scheduler before the run counts as lost.
    LOST_AFTER = 3.0

    def _check_lost(self, client: Any) -> None:
        """Runs whose task the scheduler does not know (submitted while the connection was
        being lost, so never sent, or dropped by a restarted scheduler) would wait forever:
        after :attr:`LOST_AFTER` s of that they fail with :class:`RunLost` (queued again)."""
        with self._lock:
            runs = [r for r in self._runs.values() if not r.future.done()]
        now = time.monotonic()
        runs = [r for r in runs if now - r.submitted > self.LOST_AFTER]
        if not runs:
            return
        keys = [r.task.job_id for r in runs]

        def known(dask_scheduler: Any, keys: list[str] = keys) -> list[str]:
            return [k for k in keys if k in dask_scheduler.tasks]

        present = set(client.run_on_scheduler(known))
        for run in runs:
            if run.task.job_id in present:
                run.missing_since = None
            elif run.missing_since is None:
                run.missing_since = now
            elif now - run.missing_since >= self.LOST_AFTER:
                log.warning("job %s: its Dask task is unknown to the scheduler", run.task.job_id)
                with self._lock:
                    if self._runs.get(run.task.job_id) is run:
                        del self._runs[run.task.job_id]
                try:
                    run.dask_future.release()
                except Exception:
                    pass
                if not run.future.done():
                    run.future.set_exception(
                        RunLost("the Dask scheduler lost the job's task; it is queued again")
                    )

    # -- progress -------------------------------------------------------------------------------
    def _on_event(self, event: Any) -> None:
        # Runs on the client's event loop: hand over to a thread, never block the loop.
        try:
            _, msg = event
        except (TypeError, ValueError):
            return
        if isinstance(msg, dict):
            self._events.put(msg)

    def _progress_loop(self) -> None:
        store = JobStore(self.db_path)
        try:
            while True:
                msg = self._events.get()
                if msg is None:
                    return
                try:
                    ok = store.report(
                        str(msg["job"]),
                        int(msg["attempt"]),
                        float(msg["progress"]),
                        str(msg["message"]),
                    )
                    if not ok:  # dismissed (or superseded): raise the cancel flag
                        self._set_cancel(str(msg["job"]), int(msg["attempt"]))
                except Exception:
                    log.exception("recording progress %r failed", msg)
        finally:
            store.close()

    def _set_cancel(self, job_id: str, attempt: int) -> None:
        client = self._client
        if client is None:
            return
        from distributed import Event

        try:
            Event(cancel_event_name(job_id, attempt), client=client).set()
        except Exception as exc:
            log.debug("cancel flag of %s not set: %s", job_id, exc)

    def cancel_run(self, job_id: str, attempt: int) -> None:
        """Raise the cancel flag of a running attempt (the scheduler calls it on dismissal)."""
        self._set_cancel(job_id, attempt)

    # -- Executor interface ---------------------------------------------------------------------
    def submit_task(self, task: Task) -> Future[Any]:
        """Run one attempt on the cluster under the key ``task.job_id``; the returned future
        resolves to its :class:`Outcome` once the result files are stored in
        ``task.job_dir``."""
        client = self._client
        if client is None or client.status != "running":
            raise RuntimeError(f"not connected to the Dask scheduler {self.address}")
        future: Future[Any] = Future()
        future.set_running_or_notify_cancel()
        with self._lock:
            stale = self._runs.pop(task.job_id, None)
        if stale is not None:  # a key must be free before it is used again
            stale.dask_future.release()
        dask_future = client.submit(
            run_dask_task, task, self.numba_threads, key=task.job_id, pure=False
        )
        run = _Submitted(task, dask_future, future)
        with self._lock:
            self._runs[task.job_id] = run
        dask_future.add_done_callback(lambda _f: self._fetch.submit(self._finish, run))
        return future

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Any function on the cluster (the generic ``Executor`` method)."""
        if self._client is None:
            raise RuntimeError(f"not connected to the Dask scheduler {self.address}")
        dask_future = self._client.submit(fn, *args, pure=False, **kwargs)
        future: Future[Any] = Future()
        future.set_running_or_notify_cancel()

        def done(f: Any) -> None:
            try:
                future.set_result(f.result())
            except BaseException as exc:
                future.set_exception(exc)

        dask_future.add_done_callback(lambda f: self._fetch.submit(done, f))
        return future

    def _finish(self, run: _Submitted) -> None:
        f, task = run.dask_future, run.task
        try:
            status = f.status
            if status == "cancelled":
                if run.cancelled_by_us:
                    raise RuntimeError("the run was stopped by the service")
                raise RunLost(
                    "the connection to the Dask scheduler was lost while the job ran; "
                    "it is queued again"
                )
            result: DaskResult = f.result(timeout=300)
            if (result.job_id, result.attempt) != (task.job_id, task.attempt):
                # A worker still running an earlier attempt under the same key (the job id)
                # handed that one's result over: not this attempt's, run it again.
                raise RunLost(
                    f"the cluster returned attempt {result.attempt} for attempt {task.attempt}"
                )
            outcome = result.outcome
            if run.future.done():
                return  # given up on as lost meanwhile: the job was queued again
            if outcome.status == "successful":
                store_files(Path(task.job_dir), result.files)
            run.future.set_result(outcome)
        except BaseException as exc:
            if not run.future.done():
                run.future.set_exception(exc)
        finally:
            with self._lock:
                if self._runs.get(task.job_id) is run:
                    del self._runs[task.job_id]
            try:
                f.release()  # the key is the job id: free it for a later attempt
            except Exception:
                pass
            self._clear_cancel(task)

    def _clear_cancel(self, task: Task) -> None:
        client = self._client
        if client is None or client.status != "running":
            return
        from distributed import Event

        try:
            Event(cancel_event_name(task.job_id, task.attempt), client=client).clear()
        except Exception:
            pass

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Disconnect. Runs on the cluster are cancelled (their rows stay ``running`` and the
        next start resubmits them); the cluster itself is not stopped."""
        self._shutdown.set()
        self._events.put(None)
        client = self._client
        with self._lock:
            runs = list(self._runs.values())
        for run in runs:
            run.cancelled_by_us = True
            self._set_cancel(run.task.job_id, run.task.attempt)
        if client is not None:
            try:
                if runs:
                    client.cancel([r.dask_future for r in runs], force=True)
                client.close(timeout=5)
            except Exception:
                pass
        self._fetch.shutdown(wait=False, cancel_futures=True)
        self._progress_thread.join(5.0)
        self._monitor_thread.join(5.0)

    # -- optional extras ------------------------------------------------------------------------
    def capacity(self) -> int:
        """Worker threads of the cluster now (0 while no scheduler answers)."""
        client = self._client
        if client is None or client.status != "running" or not self._warmed.is_set():
            return 0
        return sum(int(w.get("nthreads", 1)) for w in self._workers.values())

    def health(self) -> dict[str, Any]:
        client = self._client
        connected = client is not None and client.status == "running"
        workers = self._workers if connected else {}
        warm = self._warmed.is_set()
        with self._lock:
            busy = len(self._runs)
        return {
            "executor": "dask",
            "scheduler": self.address,
            "connected": connected,
            "reconnects": self.reconnects,
            # No worker at all is not healthy: "configured" is at least one; while the first
            # worker warms up, the workers are "starting", not alive.
            "configured": max(1, len(workers)),
            "alive": len(workers) if warm else 0,
            "starting": 0 if warm else len(workers),
            "warm_up_seconds": self.warm_up_seconds,
            "busy": busy,
            "threads": sum(int(w.get("nthreads", 1)) for w in workers.values()),
            "numba_threads": self.numba_threads,
            "threading_layer": WORKER_ENV["NUMBA_THREADING_LAYER"],
            "processes": [
                {
                    "address": addr,
                    "name": str(w.get("name", "")),
                    "pid": w.get("pid"),
                    "nthreads": w.get("nthreads"),
                    "state": "worker",
                }
                for addr, w in sorted(workers.items())
            ],
        }

    def kill(self, future: Future[Any]) -> bool:
        """Restart the worker running ``future`` (a run that ignored its cancel flag)."""
        client = self._client
        with self._lock:
            run = next((r for r in self._runs.values() if r.future is future), None)
        if run is None or client is None:
            return False
        key = run.task.job_id

        def where(dask_scheduler: Any, key: str = key) -> str | None:
            ts = dask_scheduler.tasks.get(key)
            return None if ts is None or ts.processing_on is None else ts.processing_on.address

        try:
            addr = client.run_on_scheduler(where)
            run.cancelled_by_us = True
            client.cancel([run.dask_future], force=True)
            if addr:
                log.warning("restarting Dask worker %s (job %s ignored its cancel flag)", addr, key)
                client.restart_workers([addr], raise_for_error=False)
            return True
        except Exception as exc:
            log.warning("could not stop job %s on Dask: %s", key, exc)
            return False
