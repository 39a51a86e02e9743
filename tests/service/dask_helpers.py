"""A real Dask cluster for the service tests: ``dask scheduler`` and ``dask worker`` processes
on 127.0.0.1 (free ports), torn down by whoever starts them (use :meth:`DaskCluster.close`
in a ``finally``)."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import time

from svc_helpers import free_port

#: Engine workers on this 2-core machine: one Numba thread, a passive OpenMP wait.
WORKER_ENV = {
    "NUMBA_NUM_THREADS": "1",
    "OMP_WAIT_POLICY": "PASSIVE",
    "NUMBA_THREADING_LAYER": "omp",
}


class DaskCluster:
    """One scheduler and ``workers`` single-threaded workers without nannies (a SIGKILL of a
    worker is then the loss of that worker, nothing restarts it)."""

    def __init__(self, log_dir: pathlib.Path, workers: int = 2) -> None:
        self.log_dir = log_dir
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler: subprocess.Popen[bytes] | None = None
        self.workers: list[subprocess.Popen[bytes]] = []
        self.n = workers
        self._count = 0

    def _popen(self, args: list[str], name: str) -> subprocess.Popen[bytes]:
        log = open(self.log_dir / f"{name}.log", "ab")  # noqa: SIM115 - closed with the process
        env = {**os.environ, **WORKER_ENV}
        try:
            return subprocess.Popen(
                [sys.executable, "-m", *args], stdout=log, stderr=subprocess.STDOUT, env=env
            )
        finally:
            log.close()

    def start_scheduler(self) -> None:
        self.scheduler = self._popen(
            [
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(self.port),
                "--no-dashboard",
            ],
            f"scheduler-{self.port}",
        )

    def start_worker(self) -> subprocess.Popen[bytes]:
        self._count += 1
        proc = self._popen(
            [
                "distributed.cli.dask_worker",
                self.address,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--name",
                f"w{self._count}",
                "--death-timeout",
                "120",
            ],
            f"worker-{self.port}-{self._count}",
        )
        self.workers.append(proc)
        return proc

    def start(self, timeout: float = 90.0) -> DaskCluster:
        self.start_scheduler()
        for _ in range(self.n):
            self.start_worker()
        self.wait_workers(self.n, timeout)
        return self

    def n_workers(self) -> int:
        from distributed import Client

        with Client(self.address, timeout=5, set_as_default=False) as c:
            return len(c.scheduler_info(n_workers=-1)["workers"])

    def wait_workers(self, n: int, timeout: float = 90.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                if self.n_workers() >= n:
                    return
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"the Dask cluster did not reach {n} workers: {self.logs()}")
            time.sleep(0.3)

    def kill_worker(self, proc: subprocess.Popen[bytes]) -> None:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)

    def kill_scheduler(self) -> None:
        if self.scheduler is not None and self.scheduler.poll() is None:
            self.scheduler.send_signal(signal.SIGKILL)
            self.scheduler.wait(10)

    def logs(self) -> str:
        return "\n".join(p.read_text()[-1500:] for p in sorted(self.log_dir.glob("*.log")))

    def close(self) -> None:
        for proc in [*self.workers, self.scheduler]:
            if proc is not None and proc.poll() is None:
                proc.terminate()
        for proc in [*self.workers, self.scheduler]:
            if proc is None:
                continue
            try:  # a graceful close takes a second or two; a test need not wait longer
                proc.wait(3)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
