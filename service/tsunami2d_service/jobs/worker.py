"""What a worker runs: one job's analysis, from its canonical scene to its result directory.

:func:`run_task` takes a picklable :class:`Task` and returns a picklable :class:`Outcome`; it
needs only the engine, the job's directory and a :class:`Channel` to the job table, so any
``Executor`` (the local process pool, a thread pool in tests) can run it. The engine run itself
is :func:`run_attempt`, which takes any channel: the Dask path (:mod:`.dask`) gives it one
that reports through Dask worker events and reads a Dask ``Event`` as the cancel flag.

* Progress (the engine's ``Progress.fraction``, 0-100 %, with a message giving the phase,
  simulated time and ETA) is written to the job's row at most every
  ``progress_interval`` seconds.
* Cancellation: the engine's ``should_stop`` reads the job's row (at most every
  ``cancel_poll_interval`` s); once the row is no longer ``running`` with this attempt (the
  job was dismissed, or restarted elsewhere) the run stops. The engine polls ``should_stop``
  only in its dynamic phase, so while a fluid fill settles and during the gravity turn-on
  the progress callback raises
  :class:`Stopped` instead, which the engine turns into a closed, incomplete result.
* Wall-time limit: an attempt still running ``wall_time_limit`` seconds after it started is
  stopped the same way (``should_stop``, or :class:`Stopped` from the progress callback) and
  fails with a diagnosis; the engine has closed its result file by then (a file stopped in the
  dynamic analysis has status ``cancelled``, during the turn-on ``incomplete``), which is kept
  and served as the failed job's partial result.
* A worker whose parent (the service) died stops too, so an orphan never computes for nobody.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..outputs import RESULT_FILE, write_outputs
from .store import JobStore

log = logging.getLogger(__name__)

#: What to do about a run stopped at the wall-time limit.
WALL_TIME_FIX = (
    "make the run cheaper (shorter run.duration, a coarser fill radius or SPH spacing, a larger "
    "run.safety_factor) or ask the operator to raise TSUNAMI2D_WALL_TIME_LIMIT"
)


@dataclass(frozen=True)
class Task:
    """One attempt of one job, as sent to a worker."""

    job_id: str
    attempt: int
    scene: str  # canonical scene JSON (the scene's own units)
    job_dir: str
    db_path: str
    progress_interval: float = 0.5
    cancel_poll_interval: float = 0.25
    wall_time_limit: float | None = None  # s from the start of the attempt; None: no limit


@dataclass(frozen=True)
class Outcome:
    """How an attempt ended: ``successful``, ``failed`` or ``dismissed`` (stopped)."""

    status: str
    message: str
    error: dict[str, Any] | None = None
    outputs: list[str] | None = None
    summary: dict[str, Any] | None = field(default=None, compare=False)


class Stopped(Exception):
    """Raised from the progress callback to stop a run the engine does not poll."""


class Channel:
    """Progress and cancel flag of one attempt, through the job table."""

    def __init__(self, db_path: str, job_id: str, attempt: int) -> None:
        self.store = JobStore(db_path)
        self.job_id = job_id
        self.attempt = attempt

    def report(self, progress: float, message: str) -> bool:
        """Write progress; False when the attempt must stop."""
        return self.store.report(self.job_id, self.attempt, progress, message)

    def running(self) -> bool:
        return self.store.still_running(self.job_id, self.attempt)

    def close(self) -> None:
        self.store.close()


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class _Monitor:
    """The engine's progress and should_stop callbacks for one attempt."""

    def __init__(self, task: Task, channel: Any) -> None:
        self.task = task
        self.channel = channel
        self.stop = False
        self.last_write = -math.inf
        self.last_check = time.monotonic()
        self.ppid = os.getppid()
        self.phase = ""
        self.phase_wall = 0.0
        self.phase_fraction = 0.0
        self.started = time.monotonic()
        self.last: Any = None  # the engine's last Progress
        self.timed_out: float | None = None  # wall seconds when the limit stopped the run

    def _over_time(self) -> bool:
        """True (and the run told to stop) once the attempt has run past its wall-time limit."""
        limit = self.task.wall_time_limit
        if self.timed_out is None and limit is not None:
            elapsed = time.monotonic() - self.started
            if elapsed > limit:
                self.timed_out = elapsed
                self.stop = True
        return self.timed_out is not None

    def _orphaned(self) -> bool:
        return os.getppid() != self.ppid

    def message(self, p: Any) -> str:
        if p.phase != self.phase:
            self.phase, self.phase_wall, self.phase_fraction = p.phase, p.wall, p.fraction
        rate = (p.fraction - self.phase_fraction) / max(p.wall - self.phase_wall, 1e-9)
        eta = (1.0 - p.fraction) / rate if rate > 0 else math.inf
        eta_text = _duration(eta) if math.isfinite(eta) else "being estimated"
        prefix = f"attempt {self.task.attempt}: " if self.task.attempt > 1 else ""
        if p.phase == "compile":
            return f"{prefix}compiling kernels (first run of this engine only, cached after)"
        if p.phase == "fill":
            return (
                f"{prefix}settling the water fill to its level: t = {p.time:.3g} s of at most "
                f"{p.end_time:g} s simulated, step {p.steps}"
            )
        if p.phase == "turn-on":
            return (
                f"{prefix}turn-on (gravity to equilibrium): t = {p.time:.3g} s of at most "
                f"{p.end_time:g} s simulated, step {p.steps}; ETA at most {eta_text}"
            )
        return (
            f"{prefix}dynamic analysis: t = {p.time:.3g} s of {p.end_time:g} s simulated, "
            f"step {p.steps}; ETA {eta_text}"
        )

    def progress(self, p: Any) -> None:
        now = time.monotonic()
        self.last = p
        msg = self.message(p)
        if now - self.last_write >= self.task.progress_interval or p.fraction >= 1.0:
            self.last_write = now
            if not self.channel.report(100.0 * p.fraction, msg):
                self.stop = True
        if p.phase in ("fill", "turn-on") and (self._over_time() or self.stop or self._orphaned()):
            why = "at the wall-time limit" if self.timed_out is not None else "dismissed"
            raise Stopped(f"{why} during {p.phase}")

    def should_stop(self) -> bool:
        if self._over_time() or self.stop or self._orphaned():
            return True
        now = time.monotonic()
        if now - self.last_check >= self.task.cancel_poll_interval:
            self.last_check = now
            if not self.channel.running():
                self.stop = True
        return self.stop


def run_task(task: Task) -> Outcome:
    """Run one attempt of a job into ``task.job_dir``, with progress and the cancel flag
    through the job table; never raises for a failed run (the Outcome says so)."""
    channel = Channel(task.db_path, task.job_id, task.attempt)
    try:
        return run_attempt(task, Path(task.job_dir), channel)
    finally:
        channel.close()


def run_attempt(task: Task, job_dir: Path, channel: Any) -> Outcome:
    """The engine run of one attempt into ``job_dir`` (emptied first), reporting through
    ``channel`` (an object with ``report(progress %, message) -> bool`` and ``running() ->
    bool``, e.g. :class:`Channel` or the Dask channel); never raises for a failed run."""
    from tsunami2d import simulate
    from tsunami2d.core.errors import NumericalInstability

    shutil.rmtree(job_dir, ignore_errors=True)  # what an interrupted attempt left
    job_dir.mkdir(parents=True)
    monitor = _Monitor(task, channel)
    if not channel.report(0.0, "setting up the model"):
        return Outcome("dismissed", "dismissed before the run started")
    try:
        summary = simulate(
            task.scene,
            job_dir / RESULT_FILE,
            progress=monitor.progress,
            should_stop=monitor.should_stop,
        )
    except Stopped:
        if monitor.timed_out is not None:
            return _timed_out(task, monitor, job_dir)
        return Outcome("dismissed", "stopped on request during turn-on")
    except NumericalInstability as exc:
        kind = type(exc).__name__
        title = "Turn-on failed" if kind == "TurnOnFailed" else "Numerical instability"
        return Outcome(
            "failed",
            f"{title.lower()}: {exc}",
            {"title": title, "detail": str(exc), "diagnosis": exc.report, "kind": kind},
        )
    except Exception as exc:
        log.exception("job %s attempt %d failed", task.job_id, task.attempt)
        return Outcome(
            "failed",
            f"the run failed: {type(exc).__name__}: {exc}",
            {"title": "Run failed", "detail": f"{type(exc).__name__}: {exc}"},
        )
    if summary.status == "cancelled":
        if monitor.timed_out is not None:
            return _timed_out(task, monitor, job_dir)
        return Outcome("dismissed", "stopped on request")
    info = summary.as_dict()
    try:
        outputs = write_outputs(job_dir, info)
    except Exception as exc:
        log.exception("job %s: writing the result summaries failed", task.job_id)
        return Outcome(
            "failed",
            f"the run finished but its results could not be summarised: {exc!r}",
            {"title": "Result summaries failed", "detail": repr(exc)},
        )
    msg = (
        f"finished: {summary.n_discs} discs, {summary.turn_on_steps} turn-on + "
        f"{summary.steps} dynamic steps in {summary.wall_time:.1f} s"
    )
    if summary.warnings:
        msg += "; warnings: " + "; ".join(summary.warnings)
    return Outcome("successful", msg, None, outputs, info)


def _timed_out(task: Task, monitor: _Monitor, job_dir: Path) -> Outcome:
    """The failed outcome of an attempt stopped at its wall-time limit, with a diagnosis."""
    limit = float(task.wall_time_limit or 0.0)
    elapsed = float(monitor.timed_out or 0.0)
    p = monitor.last
    where = "before the model was built"
    diagnosis: dict[str, Any] = {"quantity": "wall time", "value": elapsed, "limit": limit,
                                 "unit": "s", "fix": WALL_TIME_FIX}  # fmt: skip
    if p is not None:
        where = (
            f"in phase {p.phase!r} at t = {p.time:.4g} s of {p.end_time:g} s simulated, "
            f"step {p.steps}"
        )
        diagnosis.update(phase=p.phase, time=p.time, end_time=p.end_time, step=p.steps)
    kept = (job_dir / RESULT_FILE).is_file()
    detail = (
        f"the run exceeded the wall-time limit of {_duration(limit)} (TSUNAMI2D_WALL_TIME_LIMIT) "
        f"and was stopped after {_duration(elapsed)}, {where}; "
        + ("its partial result is kept (results/hdf5)" if kept else "it had written no result yet")
    )
    return Outcome(
        "failed",
        f"failed: {detail}",
        {
            "title": "Wall-time limit exceeded",
            "detail": detail,
            "diagnosis": diagnosis,
            "kind": "WallTimeLimit",
        },  # fmt: skip
    )


# -- warm-up ------------------------------------------------------------------------------------

_WARM_SCENE: dict[str, Any] = {
    "name": "warm-up",
    "materials": {
        "water": {"density": 1000.0, "normal_stiffness": 2e6},
        "grit": {"density": 2000.0, "normal_stiffness": 2e6, "friction_angle": 30.0},
        "wall": {"density": 2600.0, "normal_stiffness": 2e6, "friction_angle": 20.0},
    },
    "bodies": [
        {
            "name": "water",
            "material": "water",
            "role": "water",
            "fill": {
                "polygon": [[0, 0], [0.1, 0], [0.1, 0.06], [0, 0.06]],
                "radius": 0.01,
                "packing": "hex",
            },
        },
        {
            "name": "block",
            "material": "grit",
            "role": "rock",
            "hold_during_turn_on": True,
            "discs": [[0.2, 0.05, 0.01], [0.22, 0.05, 0.01]],
        },
    ],
    "elements": [
        {
            "name": "floor",
            "material": "wall",
            "corners": [[-0.05, -0.05], [0.35, -0.05], [0.35, 0], [-0.05, 0]],
        },
        {
            "name": "left",
            "material": "wall",
            "corners": [[-0.05, 0], [0, 0], [0, 0.3], [-0.05, 0.3]],
        },
        {
            "name": "right",
            "material": "wall",
            "corners": [[0.3, 0], [0.35, 0], [0.35, 0.3], [0.3, 0.3]],
        },
    ],
    "damping": {"local": {"normal": 0.05, "shear": 0.05}, "global": 0.1},
    "run": {"duration": 0.01, "time_step": 1e-4, "turn_on": {"max_time": 0.02}},
    "disturbances": [{"kind": "release", "bodies": ["block"], "time": 0.0}],
    "outputs": {
        "sample_interval": 0.005,
        "runup": [{"name": "right", "elements": ["floor", "right"]}],
        "gauges": {"x": [0.05]},
        "walls": [{"element": "right"}],
        "energy": True,
    },
}


def warm_up() -> float:
    """Run two tiny scenes (frictionless and frictional) so that every kernel is compiled (or
    loaded from the cache) before the first job; returns the seconds it took."""
    import copy

    from tsunami2d import simulate

    t0 = time.perf_counter()
    frictional = copy.deepcopy(_WARM_SCENE)
    frictionless = copy.deepcopy(_WARM_SCENE)
    for m in frictionless["materials"].values():
        m["friction_angle"] = 0.0
    frictionless["damping"] = {"local": {"normal": 0.0, "shear": 0.0}, "global": 0.0}
    for scene in (frictionless, frictional):
        simulate(scene, None)
    return time.perf_counter() - t0
