"""Helpers of the service tests: scenes, an in-process app driven through its lifespan with
httpx.ASGITransport, an executor that runs jobs in threads held at a gate, and a real
uvicorn server in a subprocess."""

from __future__ import annotations

import copy
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import AsyncIterator, Callable
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from contextlib import asynccontextmanager
from typing import Any

import httpx

from tsunami2d_service.app import create_app
from tsunami2d_service.settings import Settings

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "reservoir_rockfall.json"

#: A small water box (~60 discs) that runs in a fraction of a second.
BOX: dict[str, Any] = {
    "name": "box",
    "materials": {
        "water": {"density": 1000.0, "normal_stiffness": 2e6},
        "wall": {"density": 2600.0, "normal_stiffness": 2e6},
    },
    "bodies": [
        {
            "name": "water",
            "material": "water",
            "role": "water",
            "fill": {
                "polygon": [[0, 0], [0.15, 0], [0.15, 0.1], [0, 0.1]],
                "radius": 0.01,
                "packing": "hex",
            },
        }
    ],
    "elements": [
        {
            "name": "floor",
            "material": "wall",
            "corners": [[-0.05, -0.05], [0.45, -0.05], [0.45, 0], [-0.05, 0]],
        },
        {
            "name": "left",
            "material": "wall",
            "corners": [[-0.05, 0], [0, 0], [0, 0.5], [-0.05, 0.5]],
        },
        {
            "name": "right",
            "material": "wall",
            "corners": [[0.4, 0], [0.45, 0], [0.45, 0.5], [0.4, 0.5]],
        },
    ],
    "run": {"duration": 0.05, "time_step": 1e-4, "turn_on": {"skip": True}},
    "outputs": {
        "sample_interval": 0.01,
        "runup": [{"name": "right", "elements": ["floor", "right"]}],
        "gauges": {"x": [0.05, 0.2, 0.35]},
        "walls": [{"element": "right"}, {"element": "floor"}],
        "energy": True,
    },
}


def box(**run: Any) -> dict[str, Any]:
    scene = copy.deepcopy(BOX)
    scene["run"].update(run)
    return scene


def seed(duration: float = 1.5) -> dict[str, Any]:
    """The seed case, shortened: run.duration ``duration``, turn-on at most 5 s, no frames."""
    scene = json.loads(EXAMPLE.read_text())
    scene["run"]["duration"] = duration
    scene["run"]["turn_on"]["max_time"] = 5.0
    scene["outputs"]["frames"] = None
    return scene


def execute(scene: dict[str, Any]) -> dict[str, Any]:
    return {"inputs": {"scene": scene}}


class GateExecutor(Executor):
    """Runs tasks in threads, each held until :meth:`release` (or ``open=True``)."""

    def __init__(self, workers: int = 1, open: bool = False) -> None:
        self.pool = ThreadPoolExecutor(workers)
        self.gate = threading.Event()
        if open:
            self.gate.set()
        self.workers = workers
        self.started: list[Any] = []

    def capacity(self) -> int:
        return self.workers

    def release(self) -> None:
        self.gate.set()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        def held() -> Any:
            self.gate.wait(60)
            self.started.append(args)
            return fn(*args, **kwargs)

        return self.pool.submit(held)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.gate.set()
        self.pool.shutdown(wait=True, cancel_futures=cancel_futures)


@asynccontextmanager
async def running_app(
    settings: Settings, executor: Executor | None = None
) -> AsyncIterator[tuple[httpx.AsyncClient, Any]]:
    """The app with its lifespan run by hand (ASGITransport does not run it)."""
    app = create_app(settings, executor=executor or GateExecutor(open=True))
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://testserver") as c:
            yield c, app


async def wait_status(
    client: httpx.AsyncClient,
    job_id: str,
    statuses: tuple[str, ...],
    timeout: float = 60.0,
    headers: dict[str, str] | None = None,
) -> dict[str, Any]:
    import anyio

    deadline = time.monotonic() + timeout
    while True:
        doc = (await client.get(f"/jobs/{job_id}", headers=headers)).json()
        if doc["status"] in statuses:
            return doc
        if time.monotonic() > deadline:
            raise AssertionError(f"job {job_id} still {doc['status']}: {doc}")
        await anyio.sleep(0.02)


# -- a real server ---------------------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``tsunami2d serve`` in a subprocess on 127.0.0.1 and a random free port."""

    def __init__(self, data_dir: pathlib.Path, **env: str) -> None:
        self.data_dir = data_dir
        self.env = env
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[bytes] | None = None
        self.log = data_dir.parent / f"server-{self.port}.log"

    def start(self, timeout: float = 180.0) -> Server:
        env = {
            **os.environ,
            "TSUNAMI2D_NUMBA_THREADS": "1",
            "TSUNAMI2D_POLL_INTERVAL": "0.1",
            "NUMBA_THREADING_LAYER": "omp",
            **self.env,
        }
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "tsunami2d.cli",
                    "serve",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.port),
                    "--workers",
                    "1",
                    "--data-dir",
                    str(self.data_dir),
                    "--log-level",
                    "warning",
                ],
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=self.data_dir.parent,
            )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.log.read_text()[-3000:]}")
            try:
                if httpx.get(self.url + "/health", timeout=2).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"server not healthy in {timeout} s: {self.log.read_text()[-3000:]}")

    def worker_pids(self) -> list[int]:
        h = httpx.get(self.url + "/health", timeout=5).json()
        return [int(p["pid"]) for p in h["worker_processes"] if p.get("pid")]

    def kill(self) -> None:
        """SIGKILL: a crash, no shutdown of any kind."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        """SIGTERM: uvicorn's graceful shutdown."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False
