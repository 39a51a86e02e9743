"""Sweep throughput of the job service: the local worker pool against a Dask cluster.

Starts, on 127.0.0.1 and free ports, a ``tsunami2d serve`` with two local workers, then a
``dask scheduler`` with two one-thread ``dask worker`` processes and a ``tsunami2d serve``
pointed at it (``TSUNAMI2D_EXECUTOR=dask://...``), and runs the same sweeps on both:

* ``tiny``: points that compute almost nothing (100 steps of a 35-disc box), so that the time
  per point is the service's own cost: dispatch, progress, result files, bookkeeping;
* ``small``: points of ~20 000 steps (a few tenths of a second of engine time each).

For each it prints runs per minute (points / wall time from the sweep's submission to its
completion) and the per-job overhead: a point's time from ``started`` to ``finished`` in the
job table minus the engine's own ``wall_time`` (summary.json of the point), averaged.

    python benchmarks/sweep_throughput.py                 # both executors, 16 points each
    python benchmarks/sweep_throughput.py --points 32 --only dask

Everything it starts is stopped at the end (also on Ctrl-C). The numbers depend on what else
runs on the machine: on a shared machine repeat them and say so.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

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
        },  # noqa: E501
        {
            "name": "left",
            "material": "wall",
            "corners": [[-0.05, 0], [0, 0], [0, 0.5], [-0.05, 0.5]],
        },  # noqa: E501
        {
            "name": "right",
            "material": "wall",
            "corners": [[0.4, 0], [0.45, 0], [0.45, 0.5], [0.4, 0.5]],
        },  # noqa: E501
    ],
    "run": {"duration": 0.01, "time_step": 1e-4, "turn_on": {"skip": True}},
    "outputs": {
        "sample_interval": 0.01,
        "runup": [{"name": "right", "elements": ["floor", "right"]}],
        "walls": [{"element": "right"}],
    },
}
ENGINE_ENV = {
    "NUMBA_NUM_THREADS": "1",
    "OMP_WAIT_POLICY": "PASSIVE",
    "NUMBA_THREADING_LAYER": "omp",
}  # noqa: E501
CASES = {"tiny": 0.01, "small": 2.0}  # run.duration (s) of each point; time step 1e-4 s


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def processes() -> Iterator[list[subprocess.Popen[bytes]]]:
    """A list to put started processes in; all are stopped on the way out."""
    procs: list[subprocess.Popen[bytes]] = []
    try:
        yield procs
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)


def start(procs: list[subprocess.Popen[bytes]], log: Path, *args: str, **env: str) -> None:
    with open(log, "ab") as fh:
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", *args],
                stdout=fh,
                stderr=subprocess.STDOUT,
                env={**os.environ, **ENGINE_ENV, **env},
            )
        )


def serve(procs: list[subprocess.Popen[bytes]], work: Path, name: str, **env: str) -> str:
    port = free_port()
    start(
        procs,
        work / f"{name}.log",
        "tsunami2d.cli",
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--workers",
        "2",
        "--data-dir",
        str(work / name),
        "--log-level",
        "warning",
        TSUNAMI2D_NUMBA_THREADS="1",
        TSUNAMI2D_POLL_INTERVAL="0.1",
        TSUNAMI2D_REUSE_RESULTS="false",
        TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT="1000",
        **env,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        with contextlib.suppress(httpx.HTTPError):
            h = httpx.get(url + "/health", timeout=2)
            if h.status_code == 200 and h.json()["workers"]["alive"] >= 2:
                return url
        time.sleep(0.3)
    raise RuntimeError(f"{name}: not healthy; see {work / (name + '.log')}")


def _t(text: str) -> float:
    return datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def sweep(url: str, data_dir: Path, duration: float, points: int) -> dict[str, float]:
    """Run one sweep of ``points`` points; runs/min and mean per-job overhead (s)."""
    scene = copy.deepcopy(BOX)
    scene["run"]["duration"] = duration
    grid = {"materials.water.density": {"start": 990.0, "stop": 1010.0, "num": points}}
    t0 = time.perf_counter()
    r = httpx.post(
        url + "/processes/tsunami2d-sweep/execution",
        json={"inputs": {"scene": scene, "grid": grid}},
        timeout=120,
    )
    r.raise_for_status()
    sweep_id = r.json()["jobID"]
    while True:
        doc = httpx.get(f"{url}/jobs/{sweep_id}", timeout=10).json()
        if doc["status"] not in ("accepted", "running"):
            break
        time.sleep(0.05)
    wall = time.perf_counter() - t0
    assert doc["status"] == "successful", doc
    table = httpx.get(f"{url}/jobs/{sweep_id}/results/sweep", timeout=10).json()
    overheads, engine = [], []
    for p in table["points"]:
        job = httpx.get(f"{url}/jobs/{p['jobID']}", timeout=10).json()
        summary = json.loads((data_dir / "jobs" / p["jobID"] / "summary.json").read_text())
        span = _t(job["finished"]) - _t(job["started"])
        engine.append(float(summary["wall_time"]))
        overheads.append(span - engine[-1])
    return {
        "points": points,
        "wall_s": wall,
        "runs_per_min": 60.0 * points / wall,
        "engine_s_mean": sum(engine) / len(engine),
        "overhead_s_mean": sum(overheads) / len(overheads),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=16, help="points per sweep (default 16)")
    ap.add_argument("--only", choices=["local", "dask"], help="one executor only")
    ap.add_argument("--keep", action="store_true", help="keep the scratch directory")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="tsunami2d-sweep-bench-"))
    results: dict[str, dict[str, dict[str, float]]] = {}
    try:
        with processes() as procs:
            if args.only in (None, "local"):
                url = serve(procs, work, "local")
                for case, duration in CASES.items():
                    sweep(url, work / "local", duration, 2)  # warm the workers
                    results.setdefault("local (2 workers)", {})[case] = sweep(
                        url, work / "local", duration, args.points
                    )
            if args.only in (None, "dask"):
                port = free_port()
                start(
                    procs,
                    work / "scheduler.log",
                    "distributed.cli.dask_scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(port),
                    "--no-dashboard",
                )
                for i in range(2):
                    start(
                        procs,
                        work / f"worker{i}.log",
                        "distributed.cli.dask_worker",
                        f"tcp://127.0.0.1:{port}",
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                        "--name",
                        f"bench-{i}",
                    )
                url = serve(procs, work, "dask", TSUNAMI2D_EXECUTOR=f"dask://127.0.0.1:{port}")
                for case, duration in CASES.items():
                    sweep(url, work / "dask", duration, 2)
                    results.setdefault("dask (2 workers)", {})[case] = sweep(
                        url, work / "dask", duration, args.points
                    )
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    print(
        f"{'executor':<20} {'case':<6} {'points':>6} {'wall s':>8} {'runs/min':>9} "
        f"{'engine s':>9} {'overhead s':>11}"
    )
    for name, cases in results.items():
        for case, r in cases.items():
            print(
                f"{name:<20} {case:<6} {r['points']:>6} {r['wall_s']:>8.2f} "
                f"{r['runs_per_min']:>9.1f} {r['engine_s_mean']:>9.3f} "
                f"{r['overhead_s_mean']:>11.3f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
