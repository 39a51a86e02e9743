"""Round trip of the HDF5 result format (tsunami2d.results) and the PNG figures
(tsunami2d.analysis.plot).

Synthetic data only: no engine run.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from tsunami2d.results import reader as results_module
from tsunami2d.results.format import ROLE_NAMES, partial_path
from tsunami2d.results.reader import WallForces, open_result
from tsunami2d.results.writer import ResultWriter

SCENE = {"name": "flume", "units": "US", "domain": {"length": 30.0}}
PLAN = {"dt": 1e-4, "t_end": 2.0, "frame_interval": 0.5}


def make_writer(path: pathlib.Path, **kw: object) -> ResultWriter:
    args: dict[str, object] = dict(
        scene_json=json.dumps(SCENE),
        units="US",
        engine_version="0.1.0-test",
        plan=PLAN,
        metadata={"user": "tester"},
    )
    args.update(kw)
    return ResultWriter(path, **args)


def write_full(path: pathlib.Path, n_frames: int = 4) -> dict[str, np.ndarray]:
    """Write one result with every group; return the arrays written, for comparison."""
    rng = np.random.default_rng(1)
    n_discs, n_el, n_g, nt = 50, 3, 4, 101
    radius = rng.uniform(0.01, 0.02, n_discs)
    mass = 1000.0 * np.pi * radius**2
    role = np.array([0] * 40 + [1] * 5 + [2] * 3 + [3] * 2, dtype=np.int8)
    body = np.array([0] * 40 + [1] * 10, dtype=np.int32)
    pos = rng.uniform(0.0, 1.0, (n_frames, n_discs, 2))
    vel = rng.normal(size=(n_frames, n_discs, 2))
    corners = rng.uniform(0.0, 1.0, (n_frames, n_el, 4, 2))
    t = np.linspace(0.0, 2.0, nt)
    elev = np.sin(np.pi * t / 2.0) * 0.3
    inund = np.sin(np.pi * t / 2.0) * 1.5
    gauge = rng.normal(size=(nt, n_g))
    gauge[5, 1] = np.nan
    force = rng.normal(size=(nt, 2)) * 1e3
    force_nt = rng.normal(size=(nt, 2)) * 1e3
    moment = rng.normal(size=nt) * 1e2
    energy = {k: rng.normal(size=nt) for k in ("kinetic", "potential", "elastic")}
    energy["dissipated"] = np.cumsum(np.abs(rng.normal(size=nt)))
    energy["input"] = np.cumsum(np.abs(rng.normal(size=nt)))

    with make_writer(path) as w:
        w.write_static(
            "particles/discs",
            {"radius": radius, "mass": mass, "body": body, "role": role},
            units={"radius": "m", "mass": "kg"},
            attrs={"role_names": list(ROLE_NAMES)},
        )
        w.write_strings("parameters", "body_names", ["water", "block"])
        w.write_strings("particles/elements", "names", ["seawall", "bed", "slope"])
        w.write_static("observables/gauges", {"x": np.array([1.0, 2.0, 3.0, 4.0])})
        w.write_static(
            "observables/runup/right", {}, attrs={"still_water_level": 0.5, "shoreline_x": 8.0}
        )
        w.write_static(
            "observables/walls/seawall",
            {},
            attrs={"moment_point": [9.0, 0.0], "face_normal": [-1.0, 0.0]},
        )
        ps = w.time_series("particles/discs/position", unit="m", value_shape=(n_discs, 2))
        vs = w.time_series("particles/discs/velocity", unit="m/s", value_shape=(n_discs, 2))
        cs = w.time_series("particles/elements/corners", unit="m", value_shape=(n_el, 4, 2))
        for k in range(n_frames):
            ps.append(k * 10, k * 0.5, pos[k])
            vs.append(k * 10, k * 0.5, vel[k])
            cs.append(k * 10, k * 0.5, corners[k])
        re_ = w.time_series("observables/runup/right/elevation", unit="m")
        ri = w.time_series("observables/runup/right/inundation", unit="m")
        gs = w.time_series("observables/gauges/elevation", unit="m", value_shape=(n_g,))
        wf = w.time_series("observables/walls/seawall/force", unit="N/m", value_shape=(2,))
        wn = w.time_series("observables/walls/seawall/force_nt", unit="N/m", value_shape=(2,))
        wm = w.time_series("observables/walls/seawall/moment", unit="N*m/m")
        es = {k: w.time_series(f"observables/energy/{k}", unit="J") for k in energy}
        for i in range(nt):
            re_.append(i, t[i], elev[i])
            ri.append(i, t[i], inund[i])
            gs.append(i, t[i], gauge[i])
            wf.append(i, t[i], force[i])
            wn.append(i, t[i], force_nt[i])
            wm.append(i, t[i], moment[i])
            for term, series in es.items():
                series.append(i, t[i], energy[term][i])
        w.write_summary({"max_runup": {"right": 0.3}, "n_steps": 100, "tags": ["a", "b"]})
    return dict(
        radius=radius,
        mass=mass,
        role=role,
        body=body,
        pos=pos,
        vel=vel,
        corners=corners,
        t=t,
        elev=elev,
        inund=inund,
        gauge=gauge,
        force=force,
        force_nt=force_nt,
        moment=moment,
        **{f"e_{k}": v for k, v in energy.items()},
    )


def test_round_trip_every_group(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "run.h5"
    d = write_full(path)
    assert path.exists() and not partial_path(path).exists()
    r = open_result(path)

    assert r.status == "complete" and r.complete and r.diagnosis is None
    assert r.units == "US" and r.engine_version == "0.1.0-test"
    assert r.scene == SCENE and r.plan == PLAN and r.metadata == {"user": "tester"}
    assert r.summary == {"max_runup": {"right": 0.3}, "n_steps": 100, "tags": ["a", "b"]}
    assert r.created and r.finished

    np.testing.assert_array_equal(r.disc_radius, d["radius"])
    np.testing.assert_array_equal(r.disc_mass, d["mass"])
    np.testing.assert_array_equal(r.disc_role, d["role"])
    np.testing.assert_array_equal(r.disc_body, d["body"])
    assert r.role_names == ROLE_NAMES
    assert r.body_names == ["water", "block"]
    assert r.element_names == ["seawall", "bed", "slope"]

    fr = r.frames
    assert fr is not None and len(fr) == 4
    np.testing.assert_array_equal(fr.time, [0.0, 0.5, 1.0, 1.5])
    np.testing.assert_array_equal(fr.step, [0, 10, 20, 30])
    np.testing.assert_array_equal(fr.position, d["pos"])
    np.testing.assert_array_equal(fr.velocity, d["vel"])
    np.testing.assert_array_equal(fr.element_corners, d["corners"])
    assert fr.nearest(0.7) == 1

    ru = r.runup["right"]
    np.testing.assert_array_equal(ru.time, d["t"])
    np.testing.assert_array_equal(ru.elevation, d["elev"])
    np.testing.assert_array_equal(ru.inundation, d["inund"])
    assert ru.still_water_level == 0.5 and ru.shoreline_x == 8.0
    assert ru.max_elevation == pytest.approx(0.3)
    assert ru.time_of_max_elevation == pytest.approx(1.0)
    assert ru.max_inundation == pytest.approx(1.5)
    assert ru.time_of_max_inundation == pytest.approx(1.0)

    g = r.gauges
    assert g is not None
    np.testing.assert_array_equal(g.x, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(g.elevation, d["gauge"])  # NaN where dry survives
    assert g.elevation.shape == (101, 4) and np.isnan(g.elevation[5, 1])

    wall = r.walls["seawall"]
    np.testing.assert_array_equal(wall.force, d["force"])
    np.testing.assert_array_equal(wall.force_nt, d["force_nt"])
    np.testing.assert_array_equal(wall.moment, d["moment"])
    np.testing.assert_array_equal(wall.moment_point, [9.0, 0.0])
    np.testing.assert_array_equal(wall.face_normal, [-1.0, 0.0])

    e = r.energy
    assert e is not None
    for k in ("kinetic", "potential", "elastic", "dissipated", "input"):
        np.testing.assert_array_equal(getattr(e, k), d[f"e_{k}"])
    np.testing.assert_allclose(e.total, d["e_kinetic"] + d["e_potential"] + d["e_elastic"])
    assert e.balance_error[0] == 0.0
    assert "status='complete'" in repr(r)


def test_h5md_layout_and_units_attributes(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "run.h5"
    write_full(path)
    with h5py.File(path, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/author"].attrs["name"] == "Tsunami2D user"
        assert f["h5md/creator"].attrs["name"] == "tsunami2d"
        assert f["h5md/creator"].attrs["version"] == "0.1.0-test"
        assert f.attrs["status"] == "complete" and "finished" in f.attrs
        assert f["parameters"].attrs["units"] == "US"
        assert json.loads(f["parameters/scene"].asstr()[()]) == SCENE
        assert f["particles/discs/box"].attrs["dimension"] == 2
        assert json.loads(f["summary"].attrs["json"])["n_steps"] == 100
        assert f["summary"].attrs["n_steps"] == 100
        assert f["summary/max_runup"].attrs["right"] == 0.3

        expected = {
            "particles/discs/radius": "m",
            "particles/discs/mass": "kg",
            "particles/discs/role": "1",
            "particles/discs/body": "1",
            "particles/discs/position/value": "m",
            "particles/discs/position/time": "s",
            "particles/discs/velocity/value": "m/s",
            "particles/elements/corners/value": "m",
            "observables/runup/right/elevation/value": "m",
            "observables/gauges/x": "m",
            "observables/walls/seawall/force/value": "N/m",
            "observables/walls/seawall/moment/value": "N*m/m",
            "observables/energy/kinetic/value": "J",
        }
        for name, unit in expected.items():
            assert f[name].attrs["unit"] == unit, name

        missing: list[str] = []

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and "unit" not in obj.attrs:
                missing.append(name)

        f.visititems(visit)
        assert missing == []
        pos = f["particles/discs/position"]
        assert pos["step"].dtype == np.int64 and pos["time"].dtype == np.float64
        assert pos["value"].shape == (4, 50, 2) and pos["value"].chunks is not None


def test_incremental_appends_fast_and_exact(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "many.h5"
    n = 10_000
    t = np.arange(n) * 1e-3
    v = np.sin(t) * 123.456
    f2 = np.stack([np.cos(t), np.sin(t)], axis=1)
    with make_writer(path) as w:
        s = w.time_series("observables/energy/kinetic", unit="J")
        s2 = w.time_series("observables/walls/w/force", unit="N/m", value_shape=(2,))
        assert w.time_series("observables/energy/kinetic", unit="J") is s
        start = time.perf_counter()
        for i in range(n):
            s.append(i, float(t[i]), float(v[i]))
            s2.append(i, float(t[i]), f2[i])
        elapsed = time.perf_counter() - start
        assert len(s) == n
    assert elapsed < 5.0, f"{2 * n} appends took {elapsed:.2f} s"
    with h5py.File(path, "r") as f:
        g = f["observables/energy/kinetic"]
        assert g["value"].shape == (n,) and g["time"].shape == (n,)  # trimmed, no padding
        np.testing.assert_array_equal(g["value"][()], v)
        np.testing.assert_array_equal(g["time"][()], t)
        np.testing.assert_array_equal(g["step"][()], np.arange(n))
        np.testing.assert_array_equal(f["observables/walls/w/force/value"][()], f2)


def test_time_series_rejects_wrong_shape_and_redefinition(tmp_path: pathlib.Path) -> None:
    with make_writer(tmp_path / "x.h5") as w:
        s = w.time_series("observables/gauges/elevation", unit="m", value_shape=(3,))
        with pytest.raises(ValueError, match="shape"):
            s.append(0, 0.0, np.zeros(4))
        with pytest.raises(ValueError):
            w.time_series("observables/gauges/elevation", unit="ft", value_shape=(3,))
        with pytest.raises(ValueError, match="unit"):
            w.write_static("observables/gauges", {"depth": np.ones(3)})
    with pytest.raises(RuntimeError):
        s.append(1, 0.1, np.zeros(3))


def test_only_partial_exists_until_close(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "run.h5"
    w = make_writer(path)
    s = w.time_series("observables/energy/kinetic", unit="J")
    for i in range(10):
        s.append(i, 0.1 * i, float(i))
    w.flush()
    assert partial_path(path).exists() and not path.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5.partial"]

    # A run in progress is readable (what has been flushed), reported as incomplete.
    live = open_result(partial_path(path))
    assert live.status == "incomplete" and live.diagnosis
    assert live.energy is not None and len(live.energy.time) == 10
    assert open_result(path).status == "incomplete"  # falls back to <path>.partial

    final = w.close()
    assert final == path and path.exists() and not partial_path(path).exists()
    assert w.close() == path  # second close is harmless
    assert open_result(path).status == "complete"


def _engine_env() -> dict[str, str]:
    engine_dir = pathlib.Path(results_module.__file__).resolve().parents[2]
    old = os.environ.get("PYTHONPATH")
    return {
        **os.environ,
        "PYTHONPATH": f"{engine_dir}{os.pathsep}{old}" if old else str(engine_dir),
    }


def test_writer_killed_without_close_leaves_readable_partial(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "killed.h5"
    child = textwrap.dedent(
        f"""
        import os
        from tsunami2d.results.writer import ResultWriter
        w = ResultWriter(
            {str(path)!r}, scene_json="{{}}", units="SI", engine_version="x", plan={{}}
        )
        s = w.time_series("observables/energy/kinetic", unit="J")
        for i in range(20):
            s.append(i, 0.1 * i, float(i))
        w.flush()
        s.append(20, 2.0, 20.0)  # buffered, never flushed: lost
        os._exit(3)  # the process dies without closing the file
        """
    )
    proc = subprocess.run([sys.executable, "-c", child], env=_engine_env(), timeout=120)
    assert proc.returncode == 3
    assert not path.exists() and partial_path(path).exists()
    r = open_result(path)
    assert r.status == "incomplete" and r.diagnosis
    assert r.energy is not None
    np.testing.assert_array_equal(r.energy.kinetic, np.arange(20.0))


def test_partial_readable_from_another_process_while_writing(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "live.h5"
    with make_writer(path) as w:
        s = w.time_series("observables/energy/kinetic", unit="J")
        for i in range(5):
            s.append(i, 0.1 * i, float(i))
        w.flush()
        code = (
            "from tsunami2d.results.reader import open_result; "
            f"r = open_result({str(path)!r}); "
            "print(r.status, len(r.energy.time))"
        )
        out = subprocess.run(
            [sys.executable, "-c", code],
            env=_engine_env(),
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert out.returncode == 0, out.stderr
        assert out.stdout.split() == ["incomplete", "5"]
    assert open_result(path).status == "complete"


def test_exception_in_with_leaves_incomplete_readable_file(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "boom.h5"
    with pytest.raises(RuntimeError, match="solver diverged"):
        with make_writer(path) as w:
            s = w.time_series("observables/runup/left/elevation", unit="m")
            for i in range(7):
                s.append(i, 0.01 * i, 0.1 * i)
            raise RuntimeError("solver diverged at step 7")
    assert path.exists() and not partial_path(path).exists()
    r = open_result(path)
    assert r.status == "incomplete"
    assert r.diagnosis is not None and "solver diverged at step 7" in r.diagnosis
    assert len(r.runup["left"].time) == 7  # buffered samples were written on close
    np.testing.assert_allclose(r.runup["left"].elevation, 0.1 * np.arange(7))
    assert np.isnan(r.runup["left"].still_water_level)
    assert np.all(np.isnan(r.runup["left"].inundation))


def test_keyboard_interrupt_marks_cancelled(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "stop.h5"
    with pytest.raises(KeyboardInterrupt):
        with make_writer(path):
            raise KeyboardInterrupt
    assert open_result(path).status == "cancelled"
    w = make_writer(tmp_path / "c.h5")
    w.close(status="cancelled", diagnosis="cancelled by user")
    r = open_result(tmp_path / "c.h5")
    assert (r.status, r.diagnosis) == ("cancelled", "cancelled by user")


def test_missing_groups_are_absent(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "empty.h5"
    make_writer(path, metadata=None).close()
    r = open_result(path)
    assert r.status == "complete"
    assert r.runup == {} and r.walls == {}
    assert r.gauges is None and r.energy is None and r.frames is None
    assert r.disc_radius is None and r.disc_role is None and r.disc_body is None
    assert r.body_names == [] and r.element_names == []
    assert r.summary == {} and r.metadata == {}


def test_open_result_errors(tmp_path: pathlib.Path) -> None:
    with pytest.raises(FileNotFoundError):
        open_result(tmp_path / "nope.h5")
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(ValueError, match="not a Tsunami2D result"):
        open_result(junk)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1.0
    with pytest.raises(ValueError, match="not a Tsunami2D result"):
        open_result(other)
    with pytest.raises(ValueError):
        make_writer(tmp_path / "bad.h5", units="imperial")
    with pytest.raises(ValueError):
        make_writer(tmp_path / "bad.h5", scene_json="{not json")


def wall(t: np.ndarray, fn: np.ndarray) -> WallForces:
    n = len(t)
    return WallForces(
        time=t,
        force=np.stack([-fn, np.zeros(n)], axis=1),
        force_nt=np.stack([fn, np.zeros(n)], axis=1),
        moment=0.5 * fn,
        moment_point=np.zeros(2),
        face_normal=np.array([-1.0, 0.0]),
    )


def test_impulse_of_constant_force_is_exact() -> None:
    F, T = 1234.5, 3.0
    t = np.arange(13) * 0.25  # 0 .. 3 s, exact in binary
    w = wall(t, np.full_like(t, F))
    assert w.impulse_normal == F * T
    assert w.impulse_horizontal == -F * T
    t2 = np.linspace(0.0, 2.7, 1001)
    assert wall(t2, np.full_like(t2, F)).impulse_normal == pytest.approx(F * 2.7, rel=1e-12)


def test_impulse_of_triangular_pulse_is_analytic_area() -> None:
    peak, t_rise, t_fall = 5.0e4, 0.2, 0.5  # N/m, s
    t = np.linspace(0.0, 1.0, 1001)
    fn = np.interp(t, [0.0, t_rise, t_rise + t_fall, 1.0], [0.0, peak, 0.0, 0.0])
    w = wall(t, fn)
    area = 0.5 * peak * (t_rise + t_fall)
    assert w.impulse_normal == pytest.approx(area, rel=1e-12)
    assert w.impulse("normal") == pytest.approx(area, rel=1e-12)
    # Window ending at the peak: only the rising triangle.
    assert w.impulse("normal", 0.0, t_rise) == pytest.approx(0.5 * peak * t_rise, rel=1e-12)
    # A coarse, non-aligned sampling is still exact for a piecewise-linear pulse whose
    # corners are sample points.
    tc = np.array([0.0, 0.2, 0.45, 0.7, 1.0])
    fc = np.interp(tc, [0.0, t_rise, t_rise + t_fall, 1.0], [0.0, peak, 0.0, 0.0])
    assert wall(tc, fc).impulse_normal == pytest.approx(area, rel=1e-12)


def test_peaks_of_known_series() -> None:
    t = np.linspace(0.0, 4.0, 401)
    fn = 100.0 * np.exp(-(((t - 1.3) / 0.2) ** 2)) - 250.0 * np.exp(-(((t - 3.1) / 0.1) ** 2))
    w = wall(t, fn)
    v, tp = w.peak_normal
    assert v == pytest.approx(250.0) and tp == pytest.approx(3.1)
    v, tp = w.peak_horizontal  # max |fx|, fx = -fn
    assert v == pytest.approx(250.0) and tp == pytest.approx(3.1)
    v, tp = w.peak_moment
    assert v == pytest.approx(125.0) and tp == pytest.approx(3.1)


def test_plot_result_writes_pngs(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("matplotlib")
    from tsunami2d.analysis.plot import plot_result

    path = tmp_path / "run.h5"
    write_full(path, n_frames=5)
    r = open_result(path)
    for system in ("SI", "US"):
        out = tmp_path / f"fig_{system}"
        paths = plot_result(r, out, n_snapshots=3, units=system)
        names = sorted(p.name for p in paths)
        assert names == sorted(
            ["snapshots.png", "runup.png", "wall_forces.png", "gauges.png", "energy.png"]
        )
        for p in paths:
            assert p.parent == out and p.stat().st_size > 1000
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # Absent data -> figures skipped.
    empty = tmp_path / "empty.h5"
    make_writer(empty).close()
    assert plot_result(open_result(empty), tmp_path / "none") == []


def test_plot_without_matplotlib_gives_clear_error(
    tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tsunami2d.analysis.plot import plot_result

    path = tmp_path / "run.h5"
    make_writer(path).close()
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(ImportError, match=r"tsunami2d\[plot\]"):
        plot_result(open_result(path), tmp_path / "figs")
