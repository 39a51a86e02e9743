"""Issue 25 item 1, accepted requests that could exhaust the host: admission refuses what
would write too much or run too long (422 naming the field, the limit and the fix), a run past
its wall-time limit is stopped and failed with its partial result kept, a sweep stores its base
scene once and each point as its overrides. Retention is in test_retention.py."""

from __future__ import annotations

import copy
import json
import pathlib
import sqlite3
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

import anyio
import h5py
import pytest
from svc_helpers import BOX, ROOT, GateExecutor, box, execute, running_app, seed, wait_status

from tsunami2d_service.jobs.executor import WorkerDied
from tsunami2d_service.jobs.worker import Stopped, Task, _Monitor, run_attempt
from tsunami2d_service.problems import Problem
from tsunami2d_service.scenes import admit, canonical_json
from tsunami2d_service.settings import Settings
from tsunami2d_service.sweep import job_scene

pytestmark = pytest.mark.anyio

EXECUTE = "/processes/tsunami2d/execution"
SWEEP = "/processes/tsunami2d-sweep/execution"


@pytest.fixture
def nominal(monkeypatch: pytest.MonkeyPatch, tmp_path: pathlib.Path) -> None:
    """The engine's nominal throughput, whatever this machine has calibrated."""
    monkeypatch.setenv("TSUNAMI2D_CACHE_DIR", str(tmp_path / "no-calibration"))


def _refused(settings: Settings, scene: dict[str, Any]) -> Problem:
    with pytest.raises(Problem) as exc:
        admit(scene, settings)
    return exc.value


def test_the_examples_pass_the_default_limits(nominal: None) -> None:
    """Every shipped example is admitted as it is (the SPH dam break used to be a 500: its
    fill has no disc radius); the one whose table is a CSV file with that table inline."""
    from tsunami2d import load_scene

    settings = Settings()
    for path in sorted((ROOT / "examples").glob("*.json")):
        scene = json.loads(path.read_text())
        if any("csv" in d for d in scene.get("disturbances", [])):
            scene = load_scene(path).model_dump(mode="json", by_alias=True)
        est = admit(scene, settings).estimate
        assert 0 < est["result_bytes"] < settings.max_result_bytes, path.name
        assert 0 < est["wall_time_max"] < settings.max_estimated_run_time, path.name
        assert est["discs"] + est["sph_particles"] > 0, path.name


def test_the_issue_s_scenes_are_refused_with_the_field_and_the_fix(nominal: None) -> None:
    settings = Settings()
    # ~420,000 frames of the seed case's 997 discs: 12.7 GiB.
    frames = seed(600.0)
    frames["outputs"]["frames"] = {"interval": 0.001}
    doc = _refused(settings, frames)
    assert doc.status == 422 and doc.type == "/problems/scene-over-limit"
    assert doc.extra["limit"]["name"] == "max_result_bytes"
    assert doc.extra["limit"]["value"] > 12 * 1024**3
    assert doc.extra["errors"][0]["loc"] == ["inputs", "scene", "outputs", "frames", "interval"]
    assert "TSUNAMI2D_MAX_RESULT_BYTES" in doc.detail
    assert "set outputs.frames.interval to at least" in doc.detail
    # 2e12 particle-steps (100,000 discs x 2e7 steps): days of computing.
    long = box(duration=99.0, time_step=5e-6)
    long["bodies"][0]["fill"].update(polygon=[[0, 0], [1.2, 0], [1.2, 0.7], [0, 0.7]])
    long["bodies"][0]["fill"]["radius"] = 0.0015
    long["elements"][0]["corners"] = [[-0.05, -0.05], [1.3, -0.05], [1.3, 0], [-0.05, 0]]
    long["elements"][2]["corners"] = [[1.25, 0], [1.3, 0], [1.3, 1], [1.25, 1]]
    long["outputs"] = {"sample_interval": 0.05}
    doc = _refused(settings, long)
    assert doc.extra["limit"]["name"] == "max_estimated_run_time"
    assert doc.extra["limit"]["value"] > 86400  # s: more than a day
    assert doc.extra["errors"][0]["loc"] == ["inputs", "scene", "run", "duration"]
    assert "days" in doc.detail and "TSUNAMI2D_MAX_ESTIMATED_RUN_TIME" in doc.detail
    assert "shorten run.duration to at most" in doc.detail
    never = box()
    never["outputs"]["frames"] = {"interval": 1e308}  # inf steps apart: one frame, not a 500
    assert admit(never, settings).estimate["frames"] == 1


async def test_limits_over_http_name_each_field(tmp_path: pathlib.Path, nominal: None) -> None:
    """Small limits, tiny scenes: the sample interval when the series are the bulk, the SPH
    spacing when it gives too many particles (a 500 before), the run time; nothing queued."""
    s = Settings(
        data_dir=tmp_path / "d",
        numba_threads=1,
        warm_up=False,
        max_result_bytes=4 * 1024**2,
        max_estimated_run_time=2.0,
        max_discs=10_000,
    )
    async with running_app(s, GateExecutor()) as (c, _):
        series = box(duration=2.0)
        series["outputs"]["sample_interval"] = 1e-4  # every step: 20,001 samples
        doc = (await c.post(EXECUTE, json=execute(series))).json()
        assert doc["limit"]["name"] == "max_result_bytes", doc
        assert doc["errors"][0]["loc"] == ["inputs", "scene", "outputs", "sample_interval"]
        assert "set outputs.sample_interval to at least" in doc["detail"]

        sph = json.loads((ROOT / "examples" / "dam_break_sph.json").read_text())
        sph["bodies"][0]["sph"]["spacing"] = 1e-4
        r = await c.post(EXECUTE, json=execute(sph))
        assert r.status_code == 422, r.text
        assert r.json()["errors"][0]["loc"] == ["inputs", "scene", "bodies", 0, "sph", "spacing"]
        assert "SPH particles" in r.json()["detail"] and "larger spacing" in r.json()["detail"]
        sph["bodies"][0]["sph"]["spacing"] = 1e-200  # spacing**2 underflows to 0
        assert (await c.post(EXECUTE, json=execute(sph))).status_code == 422

        slow = box(duration=10.0)  # 100,000 steps of 60 discs: about 3 s at nominal speed
        doc = (await c.post(EXECUTE, json=execute(slow))).json()
        assert doc["limit"]["name"] == "max_estimated_run_time", doc
        assert doc["errors"][0]["loc"] == ["inputs", "scene", "run", "duration"]

        ok = (await c.post(EXECUTE, json=execute(box()))).json()
        for key in ("result_bytes", "frames", "samples", "wall_time_max", "throughput"):
            assert key in ok["estimate"], ok
        assert len((await c.get("/jobs")).json()["jobs"]) == 1


class _Channel:
    def report(self, progress: float, message: str) -> bool:
        return True

    def running(self) -> bool:
        return True


def test_the_size_model_matches_a_run(tmp_path: pathlib.Path) -> None:
    """The estimate of the bytes a job writes against the files of a real run: frames of
    every 10th step (with velocities) and every series the box records, within 10 %."""
    scene = box(duration=0.2)
    scene["outputs"]["frames"] = {"interval": 0.001}
    adm = admit(scene, Settings())
    job_dir = tmp_path / "job"
    out = run_attempt(Task("j", 1, adm.canonical, str(job_dir), "unused"), job_dir, _Channel())
    assert out.status == "successful", out
    written = sum(p.stat().st_size for p in job_dir.iterdir())
    assert 0.9 < adm.estimate["result_bytes"] / written < 1.1, (adm.estimate, written)
    with h5py.File(job_dir / "result.h5") as f:
        assert len(f["particles/discs/position/time"]) == adm.estimate["frames"] == 201
        assert len(f["observables/energy/kinetic/time"]) == adm.estimate["samples"] == 21


# -- the wall-time limit ---------------------------------------------------------------------------


async def test_a_run_past_its_wall_time_limit_fails_and_keeps_its_partial_result(
    settings: Settings,
) -> None:
    settings.wall_time_limit = 0.5
    async with running_app(settings, GateExecutor(open=True)) as (c, _):
        job = (await c.post(EXECUTE, json=execute(box(duration=30.0)))).json()["jobID"]
        t0 = time.monotonic()
        doc = await wait_status(c, job, ("failed", "successful"), timeout=60)
        assert doc["status"] == "failed", doc
        assert time.monotonic() - t0 < 30  # stopped, not run to the end
        assert "wall-time limit" in doc["message"] and "partial result is kept" in doc["message"]
        exc = doc["exception"]
        assert exc["title"] == "Wall-time limit exceeded"
        diagnosis = exc["diagnosis"]
        assert diagnosis["quantity"] == "wall time" and diagnosis["limit"] == 0.5
        assert diagnosis["value"] > 0.5 and diagnosis["phase"] == "dynamic"
        assert 0 < diagnosis["time"] < 30.0
        r = await c.get(f"/jobs/{job}/results/hdf5")
        assert r.status_code == 200
        path = settings.jobs_dir / job / "result.h5"
        with h5py.File(path) as f:
            assert f.attrs["status"] == "cancelled"  # closed by the engine, not torn
            assert 0 < len(f["observables/energy/kinetic/time"]) < 3001


def test_the_wall_time_limit_stops_a_turn_on_too(tmp_path: pathlib.Path) -> None:
    """During the turn-on (and a fluid fill's settling) the engine polls no flag: the
    progress callback raises, as for a dismissed job, and the outcome is a failure."""
    from tsunami2d.core.progress import Progress
    from tsunami2d_service.jobs.worker import _timed_out

    task = Task("j", 1, "{}", str(tmp_path), "db", progress_interval=0.0, wall_time_limit=0.0)
    monitor = _Monitor(task, _Channel())
    with pytest.raises(Stopped, match="wall-time limit during turn-on"):
        monitor.progress(Progress("turn-on", 1.5, 30.0, 100, 0.2, 0.01))
    out = _timed_out(task, monitor, tmp_path)
    assert out.status == "failed" and out.error is not None
    assert out.error["diagnosis"]["phase"] == "turn-on" and "no result yet" in out.message


class _Stubborn(Executor):
    """Runs nothing; a future ends only when killed (a run that never stops by itself)."""

    def __init__(self) -> None:
        self.killed: list[Future[Any]] = []

    def capacity(self) -> int:
        return 1

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        f: Future[Any] = Future()
        f.set_running_or_notify_cancel()
        return f

    def kill(self, future: Future[Any]) -> bool:
        self.killed.append(future)
        future.set_exception(WorkerDied("killed"))
        return True

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass


async def test_a_run_that_does_not_stop_at_its_limit_is_failed_and_killed(
    settings: Settings,
) -> None:
    settings.wall_time_limit = 0.2
    settings.cancel_grace = 0.2
    ex = _Stubborn()
    async with running_app(settings, ex) as (c, _):
        job = (await c.post(EXECUTE, json=execute(BOX))).json()["jobID"]
        doc = await wait_status(c, job, ("failed",), timeout=10)
        assert "did not stop by itself" in doc["message"], doc
        assert doc["exception"]["diagnosis"]["limit"] == 0.2
        with anyio.fail_after(5):
            while not ex.killed:
                await anyio.sleep(0.02)
        await anyio.sleep(0.1)  # the killed future's outcome must not change the row
        assert (await c.get(f"/jobs/{job}")).json()["status"] == "failed"


# -- sweeps: the base once, each point as its overrides -------------------------------------------


def _pile(n: int = 1500) -> dict[str, Any]:
    """The box with a held pile of ``n`` explicit discs: a scene of about 45 kB."""
    scene = copy.deepcopy(BOX)
    scene["materials"]["rock"] = {"density": 2600.0, "normal_stiffness": 2e6}
    r = 0.002
    discs = [[0.17 + 0.0041 * (k % 50), 0.12 + 0.0036 * (k // 50), r] for k in range(n)]
    scene["bodies"].append(
        {"name": "pile", "material": "rock", "role": "rock", "hold_during_turn_on": True,
         "discs": discs}
    )  # fmt: skip
    return scene


async def test_sweep_points_store_only_their_overrides(settings: Settings) -> None:
    from tsunami2d.scene import parse_scene
    from tsunami2d_service.sweep import apply_overrides, resolve_keys

    base = _pile()
    grid = {
        "materials.water.density": [900, 1000.0],  # an int where the scene has a float
        "bodies.water.fill.radius": [0.01, 0.012],
        "bodies.water.name": ["w"],  # renames the item the path above names
        "run.duration": {"start": 0.02, "stop": 0.04, "num": 5},
    }
    async with running_app(settings, GateExecutor()) as (c, app):
        db = settings.db_path
        before = db.stat().st_size
        r = await c.post(SWEEP, json={"inputs": {"scene": base, "grid": grid}})
        assert r.status_code == 201, r.text
        sweep = r.json()["jobID"]
        con = sqlite3.connect(db)
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        rows = con.execute(
            "SELECT id, length(scene), overrides, params FROM jobs WHERE parent = ?", (sweep,)
        ).fetchall()
        base_len = con.execute("SELECT length(scene) FROM jobs WHERE id = ?", (sweep,)).fetchone()
        con.close()
        assert len(rows) == 20 and base_len[0] > 40_000
        assert all(length == 0 and overrides for _, length, overrides, _ in rows)
        # 20 copies of the scene would be 0.9 MB; the points take a few hundred bytes each.
        assert db.stat().st_size - before < 300_000
        # Each point's scene, rebuilt from the base and its overrides, is exactly the canonical
        # JSON of the point's scene made whole and validated.
        store = app.state.services.store
        canonical = json.loads(canonical_json(parse_scene(base)))
        keys = {p: resolve_keys(canonical, p) for p in grid}
        for job_id, _, _, params in rows[:6]:
            point = apply_overrides(
                canonical, [(keys[p], v) for p, v in json.loads(params).items()]
            )
            job = store.get(job_id)
            assert job_scene(store, job) == canonical_json(parse_scene(point))
            assert job.estimate["discs"] > 1500
            plan = await c.get(f"/jobs/{job_id}/results/plan")
            assert plan.status_code == 200 and plan.json()["terms"]
        assert parse_scene(json.loads(job_scene(store, job))).bodies[0].name == "w"
        # A point over a limit is still named, at its own parameters.
        bad = await c.post(
            SWEEP, json={"inputs": {"scene": base, "grid": {"run.duration": [0.02, -1]}}}
        )
        assert bad.status_code == 422 and "point 1" in bad.json()["detail"]


async def test_a_sweep_point_runs_the_scene_its_overrides_make(settings: Settings) -> None:
    """The worker gets the point's canonical scene, rebuilt from the sweep's row."""
    gate = GateExecutor(workers=1, open=True)
    async with running_app(settings, gate) as (c, app):
        r = await c.post(
            SWEEP, json={"inputs": {"scene": box(), "grid": {"materials.water.density": [950]}}}
        )
        sweep = r.json()["jobID"]
        done = await wait_status(c, sweep, ("successful", "failed"), timeout=60)
        assert done["status"] == "successful", done
        [task] = [args[0] for args in gate.started]
        assert json.loads(task.scene)["materials"]["water"]["density"] == 950.0
        store = app.state.services.store
        [point] = store.children(sweep)
        assert task.scene == job_scene(store, point)
