"""Figures and files of a result (issue 28): `tsunami2d plot` (snapshot times, grid, role
colours, gauges as small multiples, SPH colouring, movie) and `tsunami2d export` (XDMF for
ParaView/VisIt, CSV of every time series).

One tiny US-units run (a basin of 28 water discs, a rock, a slide of two discs and an impactor,
three elements; 1 s, about 1.5 s of wall time once the kernels are compiled) and one synthetic
SPH result written with the ResultWriter (the SPH engine is not needed to test its pictures).
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import xml.etree.ElementTree as ET
from typing import Any

import h5py
import numpy as np
import pytest

import tsunami2d
from tsunami2d import cli
from tsunami2d.results.reader import Frames, Result, open_result
from tsunami2d.results.writer import ResultWriter

pytest.importorskip("matplotlib")

from tsunami2d.analysis import plot as P  # noqa: E402  (after the importorskip)


def tiny_basin() -> dict[str, Any]:
    """A US scene with every disc role, gauges, a wall, run-up, energy and frames."""
    water = [[0.5 + i + 0.5 * (j % 2), 0.5 + 0.87 * j, 0.5] for j in range(4) for i in range(7)]
    return {
        "name": "tiny_basin", "units": "US",
        "materials": {"water": {"unit_weight": 62.4, "normal_stiffness": 1e4},
                      "rock": {"unit_weight": 150.0, "normal_stiffness": 1e5}},
        "bodies": [
            {"name": "water", "material": "water", "role": "water", "discs": water},
            {"name": "boulder", "material": "rock", "role": "rock", "discs": [[1.5, 5.0, 0.6]]},
            {"name": "debris", "material": "rock", "role": "slide",
             "discs": [[4.0, 5.0, 0.5], [5.0, 5.0, 0.5]]},
            {"name": "meteor", "material": "rock", "role": "impactor", "discs": [[6.5, 6.0, 0.4]]},
        ],
        "elements": [
            {"name": "bed", "material": "rock", "corners": [[-1, -1], [9, -1], [9, 0], [-1, 0]]},
            {"name": "left", "material": "rock", "corners": [[-1, 0], [0, 0], [0, 8], [-1, 8]]},
            {"name": "seawall", "material": "rock", "role": "structure",
             "corners": [[8, 0], [9, 0], [9, 8], [8, 8]]},
        ],
        "run": {"duration": 1.0, "turn_on": {"skip": True}},
        "outputs": {"sample_interval": 0.05, "energy": True, "frames": {"interval": 0.25},
                    "gauges": {"x": [2.0, 4.0, 6.0]}, "walls": [{"element": "seawall"}],
                    "runup": [{"name": "right", "elements": ["seawall"],
                               "still_water_level": 3.0}]},
    }  # fmt: skip


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    path = tmp_path_factory.mktemp("tiny") / "tiny.h5"
    tsunami2d.simulate(tiny_basin(), out=path)
    return path


@pytest.fixture(scope="module")
def sph(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """A synthetic SPH result: 200 particles on a 0.05 m lattice, 3 frames, two walls."""
    path = tmp_path_factory.mktemp("sph") / "sph.h5"
    gx, gy = np.meshgrid(np.arange(20) * 0.05 + 0.025, np.arange(10) * 0.05 + 0.025)
    p0 = np.stack([gx.ravel(), gy.ravel()], axis=1)
    n = len(p0)
    corners = np.array([[[-0.2, -0.2], [1.2, -0.2], [1.2, 0.0], [-0.2, 0.0]],
                        [[1.0, 0.0], [1.2, 0.0], [1.2, 1.0], [1.0, 1.0]]])  # fmt: skip
    with ResultWriter(path, scene_json=json.dumps({"name": "sph"}), units="SI",
                      engine_version="test", plan={}) as w:  # fmt: skip
        w.write_static("particles/sph", {"mass": np.full(n, 2.5)}, units={"mass": "kg/m"},
                       attrs={"spacing": 0.05})  # fmt: skip
        w.write_strings("particles/elements", "names", ["bed", "wall"])
        ts = {
            "position": w.time_series("particles/sph/position", unit="m", value_shape=(n, 2)),
            "velocity": w.time_series("particles/sph/velocity", unit="m/s", value_shape=(n, 2)),
            "pressure": w.time_series("particles/sph/pressure", unit="Pa", value_shape=(n,)),
            "density": w.time_series("particles/sph/density", unit="kg/m^3", value_shape=(n,)),
            "corners": w.time_series("particles/elements/corners", unit="m",
                                     value_shape=(2, 4, 2)),
        }  # fmt: skip
        for k in range(3):
            v = np.stack([0.5 * k * p0[:, 0], np.zeros(n)], axis=1)
            ts["position"].append(100 * k, 0.1 * k, p0 + 0.1 * k * v)
            ts["velocity"].append(100 * k, 0.1 * k, v)
            ts["pressure"].append(100 * k, 0.1 * k, 9806.65 * (0.5 - p0[:, 1]) * (1 + k))
            ts["density"].append(100 * k, 0.1 * k, np.full(n, 1000.0 + k))
            ts["corners"].append(100 * k, 0.1 * k, corners + [0.01 * k, 0.0])
    return path


def frames_at(times: list[float]) -> Frames:
    t = np.asarray(times, dtype=np.float64)
    return Frames(time=t, step=np.arange(len(t)), position=np.zeros((len(t), 0, 2)),
                  velocity=None, element_corners=None)  # fmt: skip


# -- snapshot times and the grid ------------------------------------------------------------


def test_snapshot_times_are_even_and_round() -> None:
    seed_like = frames_at([float(k) for k in range(61)])  # 0 ... 60 s every 1 s
    assert P.snapshot_frames(seed_like, 8).tolist() == [0, 10, 20, 30, 40, 50, 60]
    assert P.snapshot_frames(seed_like, 4).tolist() == [0, 20, 40, 60]
    assert P.snapshot_frames(seed_like, 2).tolist() == [0, 60]
    assert P.snapshot_frames(seed_like, 1).tolist() == [0]
    assert len(P.snapshot_frames(seed_like, 100)) == 61
    # Frames a step after the round times (an adaptive SPH step): those.
    sph_like = frames_at([0.0, 0.1001, 0.2002, 0.3002, 0.4003, 0.5004])
    assert P.snapshot_frames(sph_like, 4).tolist() == [0, 2, 4]
    # Frames off any round times: spread evenly, first to last.
    odd = frames_at([0.0, 0.13, 0.29, 0.43, 0.55, 0.70])
    assert P.snapshot_frames(odd, 3).tolist() == [0, 2, 5]
    # Asked times: the nearest frames, each once, in order; outside the frames: refused.
    assert P.snapshot_frames(seed_like, times=[20, 0, 5.4, 5.2]).tolist() == [0, 5, 20]
    with pytest.raises(P.PlotOptionError, match=r"t = 70 s.*span 0 to 60 s every 1 s") as info:
        P.snapshot_frames(seed_like, times=[0, 70])
    assert info.value.option == "times"


def test_snapshots_are_a_grid_not_a_column() -> None:
    for n, aspect in ((8, 0.3), (7, 0.4), (5, 0.9), (4, 0.35), (2, 2.0)):
        rows, cols = P._grid_shape(n, aspect)
        assert cols >= 2 and rows * cols >= n and rows * cols - n < cols, (n, aspect)
    assert P._grid_shape(1, 0.3) == (1, 1)


def test_numbers_read() -> None:
    assert [P._num(v, 4) for v in (1000.0, 304.8, 0.25, 12.0, 6.13e6)] == [
        "1000", "304.8", "0.25", "12", "6,130,000"
    ]  # fmt: skip
    assert P._num(59.35) == "59.4" and P._num(0.10009) == "0.1" and P._num(0.0) == "0"


# -- figures of a run -----------------------------------------------------------------------


def _overlap(a: Any, b: Any) -> bool:
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_figures_of_a_tiny_run(tiny: pathlib.Path, tmp_path: pathlib.Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import to_hex
    from matplotlib.figure import Figure
    from PIL import Image

    r = open_result(tiny)
    names = [p.name for p in P.plot_result(r, tmp_path / "figs")]
    assert names == ["snapshots.png", "runup.png", "wall_forces.png", "wall_pressure.png",
                     "gauges.png", "energy.png"]  # fmt: skip
    w, h = Image.open(tmp_path / "figs" / "snapshots.png").size
    assert w > h  # 5 frames in a grid, not a column of 5

    # Every role in its own colour, named in one legend, clear of the panels' titles.
    view = P._FrameView.build(r, r.frames, P.snapshot_frames(r.frames, 8), P._US, None)
    fig = P._snapshots(Figure, view)
    FigureCanvasAgg(fig).draw()
    legend = fig.legends[0]
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == ["water", "rock", "slide", "impactor", "elements"]
    colours = [to_hex(h.get_facecolor()) for h in legend.legend_handles]
    assert len(set(colours)) == 5
    box = legend.get_window_extent()
    for ax in fig.axes:
        if ax.get_visible() and ax.get_title():
            assert not _overlap(box, ax.title.get_window_extent())
            assert "ft" in ax.get_xlabel() + ax.get_ylabel() or not ax.get_xlabel()
    assert [ax.get_title() for ax in fig.axes[:5]] == [
        "t = 0 s", "t = 0.25 s", "t = 0.5 s", "t = 0.75 s", "t = 1 s"
    ]  # fmt: skip

    # Gauges: one small panel each, titled with its x in the scene's units.
    g = P._gauges(Figure, r, P._US)
    titled = [ax.get_title(loc="left") for ax in g.axes if ax.lines]
    assert titled == ["x = 2 ft", "x = 4 ft", "x = 6 ft"]
    # The pressure profile's title says when, in words.
    checks = P._design_checks(r)
    if checks:
        text = P._pressure(Figure, checks, P._US).axes[0].get_title()
        assert "_" not in text and "pressure at t =" in text


def test_sph_water_coloured_by_speed_or_pressure(sph: pathlib.Path, tiny: pathlib.Path) -> None:
    from matplotlib.figure import Figure

    r = open_result(sph)
    idx = P.snapshot_frames(r.frames, 8)
    auto = P._FrameView.build(r, r.frames, idx, P._SI, None)
    assert auto.mode == "speed" and auto.value_label == "SPH water speed (m/s)"
    assert auto.sph_diam == pytest.approx(0.05)  # the lattice's spacing
    pressure = P._FrameView.build(r, r.frames, idx, P._SI, "pressure")
    assert pressure.value_label == "SPH water pressure (Pa)"
    assert pressure.vmax == pytest.approx(3 * 9806.65 * 0.475, rel=0.02)
    fig = P._snapshots(Figure, pressure)
    assert any(ax.get_label() == "<colorbar>" for ax in fig.axes)
    body = P._FrameView.build(r, r.frames, idx, P._SI, "body")
    assert [h.get_label() for h in body.legend_handles()] == ["SPH water", "elements"]
    # Disc water has no pressure: refused, naming what to choose.
    d = open_result(tiny)
    with pytest.raises(P.PlotOptionError, match="choose speed or body") as info:
        P.plot_result(d, "unused", color="pressure")
    assert info.value.option == "color"


def test_movie_gif_has_every_frame(tiny: pathlib.Path, tmp_path: pathlib.Path) -> None:
    from PIL import Image

    r = open_result(tiny)
    out = P.write_movie(r, tmp_path / "m.gif", color="speed")
    with Image.open(out) as im:
        assert im.n_frames == len(r.frames)
    with pytest.raises(P.PlotOptionError, match=r"\.mp4 or \.gif"):
        P.write_movie(r, tmp_path / "m.avi")


def test_movie_mp4(tiny: pathlib.Path, tmp_path: pathlib.Path) -> None:
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = P.write_movie(open_result(tiny), tmp_path / "m.mp4")
    reader = ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert sum(1 for _ in reader) == 5 and meta["size"][0] == 1280


def test_cli_plot_options(tiny: pathlib.Path, tmp_path: pathlib.Path,
                          capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    out = tmp_path / "figs"
    code = cli.main(["plot", str(tiny), "--out", str(out), "--times", "0,0.5", "--color",
                     "speed", "--units", "SI"])  # fmt: skip
    printed = capsys.readouterr().out.split()
    assert code == 0 and str(out / "snapshots.png") in printed
    for argv, where in (
        (["--times", "0,5"], "--times: no frame near t = 5 s"),
        (["--color", "pressure"], "--color: colouring by pressure"),
        (["--movie", "x.avi"], "--movie: a movie is a .mp4 or .gif"),
    ):
        code = cli.main(["plot", str(tiny), "--out", str(out), *argv])
        err = capsys.readouterr().err
        assert code == 2 and err.startswith(f"error: {where}") and err.count("\n") == 1
    for argv in (["--snapshots", "0"], ["--times", "a,b"], ["--times", "1", "--snapshots", "2"]):
        with pytest.raises(SystemExit) as info:
            cli.main(["plot", str(tiny), *argv])
        err = capsys.readouterr().err
        assert info.value.code == 2 and err.count("\n") == 1 and "Traceback" not in err
        assert err.startswith("error: tsunami2d plot: argument --")


# -- export: XDMF ---------------------------------------------------------------------------

_XDMF_TYPES = {("Float", "8"): "f8", ("Float", "4"): "f4", ("Int", "8"): "i8",
               ("Int", "4"): "i4", ("Int", "2"): "i2", ("Char", "1"): "i1"}  # fmt: skip


def _dims(item: ET.Element) -> tuple[int, ...]:
    return tuple(int(v) for v in (item.get("Dimensions") or "").split())


def check_xdmf(path: pathlib.Path) -> dict[str, list[ET.Element]]:
    """Every dataset the XDMF file refers to exists in the HDF5 file with the declared shape
    and number type, every HyperSlab selects inside it what its Dimensions say, every
    Polyvertex grid has one point per particle; returns the uniform grids of each collection."""
    root = ET.parse(path).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    collections = {g.get("Name") or "": g for g in root.find("Domain").findall("Grid")}  # type: ignore[union-attr]
    files: dict[str, h5py.File] = {}
    try:
        for item in root.iter("DataItem"):
            if item.get("Format") == "HDF":
                href, _, name = (item.text or "").strip().partition(":")
                h5 = path.parent / href
                assert h5.exists(), href
                f = files.setdefault(href, h5py.File(h5, "r"))
                assert name in f, name
                ds = f[name]
                assert ds.shape == _dims(item), name
                number = (item.get("NumberType"), item.get("Precision"))
                assert np.dtype(_XDMF_TYPES[number]) == ds.dtype, name  # type: ignore[index]
            elif item.get("ItemType") == "HyperSlab":
                select, data = list(item)
                start, stride, count = np.array((select.text or "").split(), dtype=int).reshape(
                    3, -1
                )
                shape = _dims(data)
                assert len(start) == len(shape) and np.all(stride == 1)
                assert np.all(start + count <= shape) and np.all(start >= 0)
                assert math.prod(_dims(item)) == math.prod(count.tolist())
        out = {}
        for name, coll in collections.items():
            assert coll.get("CollectionType") == "Temporal"
            grids = coll.findall("Grid")
            out[name] = grids
            for g in grids:
                topo = g.find("Topology")
                geom = g.find("Geometry/DataItem")
                assert topo is not None and geom is not None
                n_points = _dims(geom)[0]
                if topo.get("TopologyType") == "Polyvertex":
                    assert int(topo.get("NumberOfElements") or 0) == n_points
                for attr in g.findall("Attribute"):
                    item = attr.find("DataItem")
                    assert item is not None
                    n = _dims(item)[0] if attr.get("Center") == "Node" else None
                    assert n in (None, n_points)
        return out
    finally:
        for f in files.values():
            f.close()


def test_xdmf_of_discs_and_elements(tiny: pathlib.Path) -> None:
    from tsunami2d.results.xdmf import write_xdmf, xdmf_path

    path = write_xdmf(tiny)
    assert path == xdmf_path(tiny) == tiny.with_suffix(".xdmf")
    grids = check_xdmf(path)
    assert sorted(grids) == ["discs", "elements"]
    r = open_result(tiny)
    for name in ("discs", "elements"):
        times = [float(g.find("Time").get("Value")) for g in grids[name]]  # type: ignore[union-attr,arg-type]
        np.testing.assert_array_equal(times, r.frames.time)
    fields = {a.get("Name") for a in grids["discs"][0].findall("Attribute")}
    assert fields == {"velocity", "radius", "mass", "body", "role"}


def test_xdmf_of_sph_particles(sph: pathlib.Path, tmp_path: pathlib.Path) -> None:
    from tsunami2d.results.xdmf import write_xdmf

    path = write_xdmf(sph, tmp_path / "elsewhere" / "view.xdmf")  # refers back to the result
    grids = check_xdmf(path)
    assert sorted(grids) == ["elements", "sph"] and len(grids["sph"]) == 3
    fields = {a.get("Name") for a in grids["sph"][0].findall("Attribute")}
    assert fields == {"velocity", "pressure", "density", "mass"}
    with pytest.raises(ValueError, match="no frames"):
        empty = tmp_path / "empty.h5"
        ResultWriter(empty, scene_json="{}", units="SI", engine_version="t", plan={}).close()
        write_xdmf(empty)


def test_xdmf_reads_back_in_vtk(sph: pathlib.Path, tmp_path: pathlib.Path) -> None:
    """VTK's XDMF reader (ParaView's "XDMF Reader") gives the HDF5 file's values at each time.
    (meshio reads neither HyperSlab items nor moving points over time, so it cannot be the
    check here; vtk is optional: pip install vtk.)"""
    pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

    from tsunami2d.results.xdmf import write_xdmf

    reader = vtkXdmfReader()
    reader.SetFileName(str(write_xdmf(sph, tmp_path / "sph.xdmf")))
    reader.UpdateInformation()
    info = reader.GetOutputInformation(0)
    times = info.Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    r = open_result(sph)
    np.testing.assert_allclose(times, r.frames.time)
    reader.UpdateTimeStep(times[2])
    out = reader.GetOutputDataObject(0)
    blocks = {out.GetMetaData(b).Get(out.NAME()): out.GetBlock(b)
              for b in range(out.GetNumberOfBlocks())}  # fmt: skip
    water = blocks["sph"]
    xy = vtk_to_numpy(water.GetPoints().GetData())[:, :2]
    np.testing.assert_array_equal(xy, r.frames.sph_position[2])
    p = vtk_to_numpy(water.GetPointData().GetArray("pressure"))
    np.testing.assert_array_equal(p, r.frames.sph_pressure[2])
    v = vtk_to_numpy(water.GetPointData().GetArray("velocity"))[:, :2]
    np.testing.assert_array_equal(v, r.frames.sph_velocity[2])
    walls = blocks["elements"]
    assert walls.GetNumberOfCells() == 2
    corners = vtk_to_numpy(walls.GetPoints().GetData())[:, :2]
    np.testing.assert_array_equal(corners, r.frames.element_corners[2].reshape(-1, 2))


# -- export: CSV ----------------------------------------------------------------------------


def read_csv(path: pathlib.Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def test_csv_of_every_time_series(tiny: pathlib.Path, tmp_path: pathlib.Path) -> None:
    from tsunami2d.results.csv_export import write_csv

    r: Result = open_result(tiny, load_frames=False)
    paths = write_csv(r, tmp_path / "csv")
    assert [p.name for p in paths] == [
        "runup_right.csv", "gauges.csv", "wall_seawall.csv", "wall_seawall_peaks.csv",
        "wall_seawall_pressure.csv", "energy.csv",
    ]  # fmt: skip
    us = r.in_units("US")
    head, rows = read_csv(tmp_path / "csv" / "runup_right.csv")
    assert head == ["time (s)", "elevation (ft)", "inundation (ft)"]
    assert len(rows) == len(us.runup["right"].time)
    np.testing.assert_array_equal([float(v) for v, *_ in rows], us.runup["right"].time)
    head, rows = read_csv(tmp_path / "csv" / "gauges.csv")
    assert head == ["time (s)", "elevation at x = 2 ft (ft)", "elevation at x = 4 ft (ft)",
                    "elevation at x = 6 ft (ft)"]  # fmt: skip
    eta = [[math.nan if v == "" else float(v) for v in row[1:]] for row in rows]
    np.testing.assert_array_equal(eta, us.gauges.elevation)  # type: ignore[union-attr]
    head, rows = read_csv(tmp_path / "csv" / "wall_seawall.csv")
    assert head == ["time (s)", "force_x (lbf/ft)", "force_y (lbf/ft)", "force_normal (lbf/ft)",
                    "force_tangential (lbf/ft)", "moment (lbf ft/ft)"]  # fmt: skip
    np.testing.assert_array_equal([float(row[3]) for row in rows],
                                  us.walls["seawall"].force_nt[:, 0])  # fmt: skip
    head, _ = read_csv(tmp_path / "csv" / "wall_seawall_pressure.csv")
    assert head[1].startswith("push on y = 0 to ") and head[1].endswith(" ft (lbf/ft)")
    head, rows = read_csv(tmp_path / "csv" / "energy.csv")
    assert head[0] == "time (s)" and all(h.endswith("(ft lbf)") for h in head[1:])
    assert "balance_error (ft lbf)" in head
    # In SI on request.
    head, _ = read_csv(write_csv(r, tmp_path / "si", units="SI")[0])
    assert head == ["time (s)", "elevation (m)", "inundation (m)"]


def test_cli_export(tiny: pathlib.Path, tmp_path: pathlib.Path,
                    capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    csv_dir = tmp_path / "series"
    assert cli.main(["export", str(tiny), "--csv", str(csv_dir), "--xdmf"]) == 0
    printed = capsys.readouterr().out.split()
    assert str(csv_dir / "energy.csv") in printed and str(tiny.with_suffix(".xdmf")) in printed
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv, where in (
        ([], "export: say what to write"),
        (["--csv", str(blocker)], f"--csv {blocker} is a file"),
    ):
        code = cli.main(["export", str(tiny), *argv])
        err = capsys.readouterr().err
        assert code == 2 and err.startswith(f"error: {where}") and err.count("\n") == 1
    not_h5 = tmp_path / "r.h5"
    not_h5.write_text("not HDF5")
    code = cli.main(["export", str(not_h5), "--xdmf"])
    err = capsys.readouterr().err
    assert (
        code == 2
        and err == f"error: --xdmf: {not_h5} is not a Tsunami2D result (not an HDF5 file)\n"
    )
