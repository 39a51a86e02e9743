"""The engine picks its own threading layer and thread count (tsunami2d.core.threads).

Where ``libtbb12`` is installed numba prefers TBB, with which the seed case ran 400x slower
(25 against 10 000 steps/s, measured) and once never exited; users do not set
``NUMBA_THREADING_LAYER``, so the engine must pin a working layer itself."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import pytest

from tsunami2d.core import threads as _threads

#: A water column collapsing in a box: ~100 discs, 500 steps.
BOX = {
    "name": "box",
    "materials": {
        "water": {"density": 1000.0, "normal_stiffness": 2e6},
        "wall": {"density": 2600.0, "normal_stiffness": 2e6},
    },
    "bodies": [
        {"name": "water", "material": "water", "role": "water",
         "fill": {"polygon": [[0, 0], [0.15, 0], [0.15, 0.1], [0, 0.1]], "radius": 0.01,
                  "packing": "hex"}},
    ],
    "elements": [
        {"name": "floor", "material": "wall",
         "corners": [[-0.05, -0.05], [0.45, -0.05], [0.45, 0], [-0.05, 0]]},
        {"name": "left", "material": "wall",
         "corners": [[-0.05, 0], [0, 0], [0, 0.5], [-0.05, 0.5]]},
    ],
    "run": {"duration": 0.05, "time_step": 1e-4, "turn_on": {"skip": True}},
}  # fmt: skip


def _tbb_present() -> bool:
    try:
        from numba.np.ufunc import tbbpool  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


def test_a_run_with_no_threading_variable_pins_openmp_and_exits(tmp_path: Path) -> None:
    """A short scene in a fresh process with no NUMBA_THREADING_LAYER nor OMP_WAIT_POLICY set,
    as a user runs it, on this machine where TBB may be installed (.ci/run installs libtbb12):
    it finishes well inside the timeout, exits, and ran on OpenMP, not TBB."""
    (tmp_path / "scene.json").write_text(json.dumps(BOX))
    code = textwrap.dedent(
        f"""
        import json, numba, tsunami2d
        s = tsunami2d.simulate({str(tmp_path / "scene.json")!r}, threads=2)
        print(json.dumps({{"layer": numba.threading_layer(), "threads": s.threads,
                           "status": s.status}}))
        """
    )
    env = {
        k: v for k, v in os.environ.items() if k not in ("NUMBA_THREADING_LAYER", "OMP_WAIT_POLICY")
    }
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["status"] == "complete"
    assert out["layer"] == "omp", f"ran on {out['layer']} (TBB present: {_tbb_present()})"
    assert "omp layer" in out["threads"]


def test_without_libgomp_the_layer_falls_back_to_workqueue(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where OpenMP cannot be loaded the engine chooses numba's own workqueue, never TBB."""
    monkeypatch.delenv("NUMBA_THREADING_LAYER", raising=False)
    monkeypatch.setattr(_threads, "_omp_loads", lambda: False)
    before = numba.config.THREADING_LAYER
    try:
        assert _threads.pin_threading_layer() == "workqueue"
        assert os.environ["NUMBA_THREADING_LAYER"] == "workqueue"
    finally:
        numba.config.THREADING_LAYER = before


def test_a_user_choice_of_layer_is_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NUMBA_THREADING_LAYER", "workqueue")
    before = numba.config.THREADING_LAYER
    try:
        assert _threads.pin_threading_layer() == "workqueue"
    finally:
        numba.config.THREADING_LAYER = before


def test_small_models_run_on_one_thread_and_the_callers_count_comes_back() -> None:
    """Below 2 x MIN_PARTICLES_PER_EXTRA_THREAD a second thread does not pay (measured: the
    997-disc seed case is no faster on two); the caller's thread count is restored."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        g = _threads.ThreadGovernor(997)
        assert g.threads == 1 and numba.get_num_threads() == 1
        assert "a second thread does not pay" in g.describe()
        g.close()
        assert numba.get_num_threads() == 2
        big = _threads.ThreadGovernor(10 * _threads.MIN_PARTICLES_PER_EXTRA_THREAD)
        assert big.threads == 2
        big.close()
        asked = _threads.ThreadGovernor(997, requested=2)
        assert asked.threads == 2 and numba.get_num_threads() == 2
        asked.close()
    finally:
        numba.set_num_threads(before)


def test_a_busy_machine_takes_threads_away(monkeypatch: pytest.MonkeyPatch) -> None:
    """Other work keeping a core busy: a large model drops to the cores left idle at the next
    look, and comes back when they are free again (the counters are faked: busy, total CPU s)."""
    if numba.config.NUMBA_NUM_THREADS < 2 or (os.cpu_count() or 1) != 2:
        pytest.skip("written for a 2-core machine")
    clock = {"t": 0.0, "busy": 0.0, "total": 0.0}
    monkeypatch.setattr(_threads.time, "monotonic", lambda: clock["t"])
    monkeypatch.setattr(_threads, "_busy_ticks", lambda: (clock["busy"], clock["total"]))
    monkeypatch.setattr(_threads, "_own_cpu", lambda: 0.0)
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        g = _threads.ThreadGovernor(10 * _threads.MIN_PARTICLES_PER_EXTRA_THREAD)
        assert g.threads == 2

        def elapse(seconds: float, others_busy_cores: float) -> None:
            clock["t"] += seconds
            clock["total"] += 2 * seconds
            clock["busy"] += others_busy_cores * seconds

        elapse(_threads.RECHECK_SECONDS, 1.0)  # another process holds one core
        g.recheck()
        assert g.threads == 1 and numba.get_num_threads() == 1
        elapse(_threads.RECHECK_SECONDS, 0.0)
        g.recheck()
        assert g.threads == 2
        g.close()
    finally:
        numba.set_num_threads(before)


def test_this_test_session_runs_on_the_pinned_layer() -> None:
    """conftest starts numba's pool (set_num_threads) before any test imports the engine: it
    must pin the layer first, or the whole suite runs on TBB where it is installed."""
    import tsunami2d

    tsunami2d.simulate(BOX)
    assert numba.threading_layer() == numba.config.THREADING_LAYER
    if os.environ.get("NUMBA_THREADING_LAYER", "omp") == "omp" and _threads._omp_loads():
        assert numba.threading_layer() == "omp"
