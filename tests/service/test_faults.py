"""Fault tests against a real ``tsunami2d serve`` (issue 25, "Checks that stay"): kill -9 of a
worker process and of the server process while jobs run and wait in the queue.

Every job must reach a terminal state with a correct result and none may run twice to
completion:

* correct: the job that went through the fault holds the same result as the same scene run
  cleanly on the same service (result reuse is off, so each job really runs): every JSON
  output bit-identical (their SHA-256 in the manifests), and every dataset and attribute of the
  HDF5 file identical except its wall-clock readings (created and finished times; wall time,
  compile time and particle-steps per second in ``/summary``), the engine being deterministic
  on one Numba thread;
* not twice: a job that had finished before the fault keeps the very manifest it wrote (same
  inode and mtime: no second run recreated its directory) and its attempt count; a job queued
  behind the fault runs once (attempt 1); the interrupted one runs once more (attempt 2), and
  the service logs exactly one requeue.

``test_jobs.py`` tests the scheduler's requeue of a dead worker's job with a fake executor and
``test_e2e.py`` the recovery of a killed server's queue (its statuses, not its results); here
the real processes die. Scenes: a ~200-disc water box, 0.5 s simulated (about a second of
engine time each).
"""

from __future__ import annotations

import copy
import json
import os
import pathlib
import signal
import time
from typing import Any

import h5py
import httpx
import numpy as np
from svc_helpers import BOX, Server, execute, pid_alive

#: Result reuse off (each job runs), progress written and the cancel flag read often.
ENV = {
    "TSUNAMI2D_REUSE_RESULTS": "false",
    "TSUNAMI2D_PROGRESS_INTERVAL": "0.05",
    "TSUNAMI2D_CANCEL_POLL_INTERVAL": "0.05",
}
TERMINAL = ("successful", "failed", "dismissed")
#: Attributes of the HDF5 file that are wall-clock readings, not the physics: the file's
#: creation and closing times, the run's wall time, compile time and speed (/summary).
WALL_CLOCK = {"created", "finished", "wall_time", "compile_time", "particle_steps_per_second"}


def tiny() -> dict[str, Any]:
    """A water box of ~200 discs released against the right wall: 0.5 s, 25 000 steps."""
    scene = copy.deepcopy(BOX)
    scene["name"] = "fault-box"
    scene["bodies"][0]["fill"]["polygon"] = [[0, 0], [0.38, 0], [0.38, 0.2], [0, 0.2]]
    scene["run"].update(duration=0.5, time_step=2e-5)
    return scene


def submit(url: str, scene: dict[str, Any]) -> str:
    r = httpx.post(f"{url}/processes/tsunami2d/execution", json=execute(scene), timeout=30)
    assert r.status_code == 201, r.text
    return str(r.json()["jobID"])


def status(url: str, job: str) -> dict[str, Any]:
    r = httpx.get(f"{url}/jobs/{job}", timeout=10)
    assert r.status_code == 200, r.text
    return dict(r.json())


def wait(url: str, job: str, until: Any, timeout: float = 90.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        doc = status(url, job)
        if until(doc):
            return doc
        assert time.monotonic() < deadline, doc
        time.sleep(0.02)


def finished(url: str, job: str) -> dict[str, Any]:
    return wait(url, job, lambda d: d["status"] in TERMINAL)


def computing(url: str, job: str) -> dict[str, Any]:
    """Wait until ``job`` is in its dynamic analysis (well into its run, far from its end)."""
    return wait(url, job, lambda d: d["status"] == "running" and "dynamic" in d["message"])


def completion(data: pathlib.Path, job: str) -> tuple[int, int]:
    """Identity of the manifest a completed run wrote: a second run would make a new one."""
    st = (data / "jobs" / job / "manifest.json").stat()
    return st.st_ino, st.st_mtime_ns


def _h5(path: pathlib.Path) -> dict[str, Any]:
    """Every dataset and attribute of an HDF5 file, the wall-clock figures left out."""
    out: dict[str, Any] = {}

    def attrs(name: str, obj: Any) -> None:
        for key, value in obj.attrs.items():
            if key in WALL_CLOCK:
                continue
            if key == "json":  # the summary again, as JSON
                value = {k: v for k, v in json.loads(value).items() if k not in WALL_CLOCK}
            out[f"{name}@{key}"] = value
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]

    with h5py.File(path, "r") as f:
        attrs("/", f)
        f.visititems(attrs)
    return out


def assert_same_result(data: pathlib.Path, job: str, clean: str) -> None:
    """``job`` holds exactly the result of ``clean`` (the same scene, run without a fault)."""
    got = json.loads((data / "jobs" / job / "manifest.json").read_text())
    ref = json.loads((data / "jobs" / clean / "manifest.json").read_text())
    assert got["outputs"] == ref["outputs"] and got["status"] == ref["status"] == "complete"
    varying = {"summary.json", "result.h5"}  # they carry the wall time
    assert {k: v for k, v in got["files"].items() if k not in varying} == {
        k: v for k, v in ref["files"].items() if k not in varying
    }
    a = _h5(data / "jobs" / job / "result.h5")
    b = _h5(data / "jobs" / clean / "result.h5")
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(np.asarray(a[key]), np.asarray(b[key]), err_msg=key)


def test_kill_9_of_a_worker_reruns_its_job_once(tmp_path: pathlib.Path) -> None:
    data = tmp_path / "data"
    srv = Server(data, **ENV).start()
    try:
        url = srv.url
        clean = submit(url, tiny())
        assert finished(url, clean)["status"] == "successful"
        clean_run = completion(data, clean)

        victim = submit(url, tiny())
        behind = submit(url, tiny())  # queued while the victim runs
        at_kill = computing(url, victim)
        [pid] = srv.worker_pids()
        os.kill(pid, signal.SIGKILL)

        done = {job: finished(url, job) for job in (victim, behind)}
        assert done[victim]["status"] == "successful", done[victim]
        assert done[victim]["attempt"] == 2, done[victim]
        assert at_kill["progress"] < 100
        assert done[behind]["status"] == "successful", done[behind]
        assert "attempt" not in done[behind]  # ran once
        assert not pid_alive(pid) and srv.worker_pids() != [pid]  # a fresh worker
        for job in (victim, behind):
            assert_same_result(data, job, clean)
        assert completion(data, clean) == clean_run
        assert status(url, clean)["status"] == "successful"
        log = srv.log.read_text()
        assert log.count(f"job {victim} queued again: its worker died") == 1, log
        assert "queued again" not in log.replace(f"job {victim} queued again", "")
    finally:
        srv.stop()


def test_kill_9_of_the_server_loses_no_job_and_runs_none_twice(tmp_path: pathlib.Path) -> None:
    data = tmp_path / "data"
    srv = Server(data, **ENV).start()
    try:
        url = srv.url
        before = submit(url, tiny())  # finished before the crash
        assert finished(url, before)["status"] == "successful"
        before_run = completion(data, before)
        running = submit(url, tiny())
        queued = submit(url, tiny())
        computing(url, running)
        assert status(url, queued)["status"] == "accepted"
        workers = srv.worker_pids()
        srv.kill()  # a crash: no shutdown at all
        deadline = time.monotonic() + 10
        while any(pid_alive(p) for p in workers):  # orphaned workers stop by themselves
            assert time.monotonic() < deadline, "an orphaned worker kept running"
            time.sleep(0.05)

        srv = Server(data, **ENV).start()
        url = srv.url
        health = httpx.get(f"{url}/health", timeout=10).json()
        assert health["recovered_at_start"] == {
            "successful": 0,
            "requeued": 1,
            "failed": 0,
            "cleaned": 0,
        }
        done = {job: finished(url, job) for job in (running, queued)}
        assert done[running]["status"] == "successful", done[running]
        assert done[running]["attempt"] == 2
        assert done[queued]["status"] == "successful", done[queued]
        assert "attempt" not in done[queued]
        again = status(url, before)
        assert again["status"] == "successful" and "attempt" not in again
        assert completion(data, before) == before_run  # not run again
        for job in (running, queued):
            assert_same_result(data, job, before)
        # each served output matches its stored checksum (the ETag) after the restart
        manifest = json.loads((data / "jobs" / running / "manifest.json").read_text())
        r = httpx.get(f"{url}/jobs/{running}/results/runup", timeout=10)
        assert r.status_code == 200
        assert r.headers["etag"] == f'"{manifest["files"]["runup.json"]["sha256"]}"'
    finally:
        srv.stop()
