"""Where runs execute: a small ``concurrent.futures.Executor`` interface and its local pool.

The scheduler needs only ``submit(fn, *args) -> Future`` and ``shutdown(...)``, i.e. any
:class:`concurrent.futures.Executor` (a ``ThreadPoolExecutor`` runs jobs in-process in tests; a
Dask ``distributed.Client`` has the same two methods). An executor may also offer the optional
methods of :class:`ExecutorInfo` (capacity, health, killing a run that ignores its cancel
flag); the scheduler uses them when present.

:class:`LocalExecutor` is the embedded default: ``workers`` processes of the ``spawn`` context
(never ``fork``: the service has threads), each with its own pipe, so the pool knows which
worker runs which future, notices a worker that dies (its future fails with
:class:`WorkerDied` and a fresh worker replaces it) and can kill one run without touching the
others. Each worker sets its Numba threads (cores // workers by default) and threading layer
before Numba is imported, then warms the JIT cache by running two tiny scenes. Worker 0 warms
alone first, so that a cold cache is compiled by one process only (concurrent compiles into
one ``cache=True`` directory can corrupt it); the others start once it is ready and then
merely load the cached kernels.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

log = logging.getLogger(__name__)


class WorkerDied(RuntimeError):
    """The worker process running a task ended before returning its result."""


@runtime_checkable
class ExecutorInfo(Protocol):
    """Optional extras of an executor (duck-typed; all may be absent)."""

    def capacity(self) -> int:
        """How many tasks run at once."""
        ...

    def health(self) -> dict[str, Any]:
        """Workers configured, alive, busy, and what else the executor knows."""
        ...

    def kill(self, future: Future[Any]) -> bool:
        """Stop the run behind ``future`` the hard way; True if there was one."""
        ...


def _worker_main(
    conn: multiprocessing.connection.Connection,
    index: int,
    threads: int,
    warm: bool,
    env: dict[str, str],
) -> None:
    """Body of a worker process: configure Numba, warm up, then run tasks until told to stop
    (``None``) or until the service's end of the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the service's to handle
    for key, value in env.items():
        os.environ.setdefault(key, value)
    import numba  # after the environment it reads

    numba.set_num_threads(
        max(1, min(threads, int(getattr(numba.config, "NUMBA_NUM_THREADS", threads))))
    )
    warm_seconds = 0.0
    if warm:
        from .worker import warm_up

        warm_seconds = warm_up()
    layer: str
    try:
        layer = str(numba.threading_layer())
    except ValueError:  # no parallel kernel has run yet
        layer = str(getattr(numba.config, "THREADING_LAYER", "default"))
    conn.send(
        (
            "ready",
            {
                "pid": os.getpid(),
                "index": index,
                "numba_threads": numba.get_num_threads(),
                "threading_layer": layer,
                "warm_up_seconds": round(warm_seconds, 3),
            },
        )
    )
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        task_id, fn, args, kwargs = msg
        try:
            value = fn(*args, **kwargs)
            reply = ("result", task_id, True, value)
        except BaseException as exc:
            reply = ("result", task_id, False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # the value or exception would not pickle
            conn.send(("result", task_id, False, RuntimeError(f"unpicklable result: {exc!r}")))


@dataclass
class _Worker:
    index: int
    process: Any  # multiprocessing.process.BaseProcess
    conn: multiprocessing.connection.Connection
    state: str = "starting"  # starting | idle | busy | stopping | dead
    task: tuple[int, Future[Any]] | None = None
    info: dict[str, Any] = field(default_factory=dict)
    started: float = field(default_factory=time.monotonic)


class LocalExecutor(Executor):
    """A pool of ``workers`` spawn-context processes (see the module docstring)."""

    def __init__(
        self,
        workers: int = 1,
        *,
        threads: int = 1,
        warm_up: bool = True,
        env: dict[str, str] | None = None,
        max_failed_starts: int = 3,
    ) -> None:
        if workers < 1:
            raise ValueError("workers must be >= 1")
        self.n_workers = workers
        self.threads = threads
        self.warm = warm_up
        self.env = {
            "NUMBA_THREADING_LAYER": "omp",
            "OMP_WAIT_POLICY": "PASSIVE",
            "NUMBA_NUM_THREADS": str(threads),
            **(env or {}),
        }
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.RLock()
        self._workers: dict[int, _Worker] = {}
        self._pending: deque[
            tuple[int, Future[Any], Callable[..., Any], tuple[Any, ...], dict[str, Any]]
        ] = deque()
        self._next_id = 0
        self._shutdown = False
        self._failed_starts = 0
        self._max_failed_starts = max_failed_starts
        self._wake_r, self._wake_w = self._ctx.Pipe(duplex=False)
        self._first_ready = threading.Event()
        self._spawn(0)
        self._collector = threading.Thread(target=self._collect, name="executor", daemon=True)
        self._collector.start()

    # -- Executor interface ---------------------------------------------------------------------
    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit after shutdown")
            future: Future[Any] = Future()
            self._next_id += 1
            self._pending.append((self._next_id, future, fn, args, kwargs))
            self._dispatch()
            return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop the pool. ``cancel_futures`` cancels tasks not yet started; ``wait=False``
        also terminates running tasks (their futures fail with :class:`WorkerDied`);
        ``wait=True`` lets them finish first."""
        with self._lock:
            if self._shutdown:
                return
            self._shutdown = True
            if cancel_futures:
                while self._pending:
                    self._pending.popleft()[1].cancel()
            for w in self._workers.values():
                if w.state == "idle" or (w.state == "starting" and not wait):
                    self._stop_worker(w)
                elif w.state == "busy" and not wait:
                    w.process.terminate()
        self._poke()
        deadline = time.monotonic() + (3600.0 if wait else 5.0)
        for w in list(self._workers.values()):
            w.process.join(max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join(2.0)
        self._collector.join(5.0)
        with self._lock:
            for w in self._workers.values():
                if w.task is not None and not w.task[1].done():
                    w.task[1].set_exception(WorkerDied("the executor was shut down"))
            while self._pending:
                self._pending.popleft()[1].cancel()

    # -- optional extras ------------------------------------------------------------------------
    def capacity(self) -> int:
        return self.n_workers

    def health(self) -> dict[str, Any]:
        with self._lock:
            workers = list(self._workers.values())
            return {
                "configured": self.n_workers,
                "alive": sum(w.process.is_alive() and w.state in ("idle", "busy") for w in workers),
                "starting": sum(w.state == "starting" for w in workers),
                "busy": sum(w.state == "busy" for w in workers),
                "pending": len(self._pending),
                "numba_threads": self.threads,
                "threading_layer": next(
                    (w.info.get("threading_layer") for w in workers if w.info),
                    self.env.get("NUMBA_THREADING_LAYER"),
                ),
                "processes": [
                    {
                        "index": w.index,
                        "pid": w.process.pid,
                        "state": w.state,
                        **{k: v for k, v in w.info.items() if k not in ("index", "pid")},
                    }
                    for w in sorted(workers, key=lambda w: w.index)
                ],
            }

    def kill(self, future: Future[Any]) -> bool:
        with self._lock:
            for w in self._workers.values():
                if w.task is not None and w.task[1] is future and w.process.is_alive():
                    log.warning("killing worker %d (pid %s)", w.index, w.process.pid)
                    w.process.kill()
                    return True
        return False

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until the first worker has warmed up (True) or ``timeout`` passes."""
        return self._first_ready.wait(timeout)

    # -- internals ------------------------------------------------------------------------------
    def _spawn(self, index: int) -> None:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=_worker_main,
            args=(child, index, self.threads, self.warm, self.env),
            name=f"tsunami2d-worker-{index}",
            daemon=True,
        )
        process.start()
        child.close()
        self._workers[index] = _Worker(index, process, parent)

    def _stop_worker(self, w: _Worker) -> None:
        w.state = "stopping"
        try:
            w.conn.send(None)
        except OSError:
            pass

    def _poke(self) -> None:
        try:
            self._wake_w.send(b"")
        except OSError:
            pass

    def _dispatch(self) -> None:
        """Send pending tasks to idle workers (caller holds the lock)."""
        idle = [w for w in self._workers.values() if w.state == "idle"]
        while self._pending and idle:
            task_id, future, fn, args, kwargs = self._pending.popleft()
            if not future.set_running_or_notify_cancel():
                continue
            w = idle.pop(0)
            try:
                w.conn.send((task_id, fn, args, kwargs))
            except Exception as exc:  # could not pickle the task, or the pipe broke
                future.set_exception(exc)
                idle.insert(0, w)
                continue
            w.state = "busy"
            w.task = (task_id, future)

    def _collect(self) -> None:
        while True:
            with self._lock:
                if self._shutdown and all(
                    not w.process.is_alive() or w.state == "dead" for w in self._workers.values()
                ):
                    return
                waitables: list[Any] = [self._wake_r]
                for w in self._workers.values():
                    if w.state != "dead":
                        waitables += [w.conn, w.process.sentinel]
            ready = multiprocessing.connection.wait(waitables, timeout=1.0)
            with self._lock:
                if self._wake_r in ready:
                    while self._wake_r.poll():
                        try:
                            self._wake_r.recv_bytes()
                        except (EOFError, OSError):
                            break
                for w in list(self._workers.values()):
                    if w.state == "dead":
                        continue
                    if w.conn in ready:
                        self._receive(w)
                    if w.process.sentinel in ready or not w.process.is_alive():
                        self._reap(w)
                self._dispatch()

    def _receive(self, w: _Worker) -> None:
        try:
            while w.conn.poll():
                msg = w.conn.recv()
                if msg[0] == "ready":
                    w.info = dict(msg[1])
                    w.state = "idle" if not self._shutdown else "stopping"
                    self._failed_starts = 0
                    if self._shutdown:
                        self._stop_worker(w)
                    elif not self._first_ready.is_set():
                        self._first_ready.set()
                        # The cache is warm: start the others (they only load it).
                        for i in range(1, self.n_workers):
                            if i not in self._workers:
                                self._spawn(i)
                elif msg[0] == "result":
                    _, task_id, ok, value = msg
                    task, w.task = w.task, None
                    if w.state == "busy":
                        w.state = "idle"
                    if self._shutdown and w.state == "idle":
                        self._stop_worker(w)
                    if task is not None and task[0] == task_id and not task[1].done():
                        if ok:
                            task[1].set_result(value)
                        else:
                            task[1].set_exception(value)
        except (EOFError, OSError):
            pass  # the process is gone; _reap handles it

    def _reap(self, w: _Worker) -> None:
        w.process.join(0.1)
        if w.process.is_alive():
            return
        was = w.state
        w.state = "dead"
        w.conn.close()
        if w.task is not None and not w.task[1].done():
            w.task[1].set_exception(
                WorkerDied(
                    f"worker {w.index} (pid {w.process.pid}) ended with exit code "
                    f"{w.process.exitcode} while running the task"
                )
            )
        w.task = None
        if self._shutdown:
            return
        if was == "starting":
            self._failed_starts += 1
            log.error("worker %d died while starting (exit code %s)", w.index, w.process.exitcode)
            if self._failed_starts >= self._max_failed_starts:
                log.error("workers keep dying at start-up; not starting more")
                return
        else:
            log.warning(
                "worker %d (pid %s) died (exit code %s); starting a new one",
                w.index,
                w.process.pid,
                w.process.exitcode,
            )
        del self._workers[w.index]
        if w.index == 0 or self._first_ready.is_set():
            self._spawn(w.index)
