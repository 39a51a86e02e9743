"""``client.sweep(scene, grid)`` (Client and AsyncClient, in-process service) and the CLI
``tsunami2d sweep`` against a real ``tsunami2d serve`` (the local worker pool)."""

from __future__ import annotations

import csv
import io
import json
import pathlib

import pytest
from client_helpers import Mode, app_session
from svc_helpers import Server, box

import tsunami2d_client as t2c
from tsunami2d.cli import main as tsunami2d_main
from tsunami2d_client.cli import parse_param
from tsunami2d_service.settings import Settings

pytestmark = pytest.mark.anyio


async def test_sweep_table_csv_plot_points(
    mode: Mode, service_settings: Settings, tmp_path: pathlib.Path
) -> None:
    async with app_session(mode, service_settings) as (client, _):
        grid = {"run.duration": [0.02, 0.04], "materials.water.density": range(900, 1001, 100)}
        sweep = await mode(client.sweep, box(), grid)
        assert isinstance(sweep, t2c.AsyncSweep if mode.is_async else t2c.Sweep)
        assert sweep.estimate is not None and sweep.estimate["points"] == 4
        await mode(sweep.wait, progress=False)
        assert sweep.status == "successful" and sweep.progress == 100
        table = await mode(sweep.table)
        assert table.parameters == ["run.duration", "materials.water.density"]
        assert table.column("materials.water.density") == [900, 1000, 900, 1000]
        points = await mode(sweep.points)
        assert [p.id for p in points] == [p.job_id for p in table]
        for point, job in zip(table, points, strict=True):
            runup = await mode(job.runup)
            assert point.max_runup["right"] == runup["right"].max_elevation
        rows = list(csv.DictReader(io.StringIO(await mode(sweep.csv))))
        assert [r["jobID"] for r in rows] == [p.job_id for p in table]
        png = await mode(sweep.plot, tmp_path)
        assert png.read_bytes()[:4] == b"\x89PNG"
        again = await mode(client.jobs.get, sweep.id)
        assert isinstance(again, t2c.AsyncSweep if mode.is_async else t2c.Sweep)

        with pytest.raises(t2c.ValidationFailed) as err:
            await mode(client.sweep, box(), {"run.nope": [1.0]})
        assert ("inputs", "grid", "run.nope") in [tuple(e.loc) for e in err.value.errors]
        with pytest.raises(ValueError, match="empty"):
            await mode(client.sweep, box(), {"run.duration": []})


def test_parse_param() -> None:
    assert parse_param("run.duration=10,20") == ("run.duration", [10, 20])
    assert parse_param("a.b=1:2:3") == ("a.b", {"start": 1.0, "stop": 2.0, "num": 3})
    assert parse_param('a=[1, "x"]') == ("a", [1, "x"])
    assert parse_param("bodies.0.fill.packing=hex,square") == (
        "bodies.0.fill.packing",
        ["hex", "square"],
    )
    with pytest.raises(ValueError):
        parse_param("run.duration")


def test_cli_sweep(
    server: Server, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "box.json"
    scene = box()
    scene["name"] = "box-cli-sweep"
    path.write_text(json.dumps(scene))
    out_csv, out_png = tmp_path / "sweep.csv", tmp_path / "sweep.png"
    argv = ["sweep", str(path), "--server", server.url, "-p", "run.duration=0.02:0.04:3"]
    extra = ["--wait", "--no-progress", "--csv", str(out_csv), "--plot", str(out_png)]
    code = tsunami2d_main([*argv, *extra])
    out, err = capsys.readouterr()
    assert code == 0, err
    sweep_id, *lines = out.splitlines()
    assert "3 points" in err
    assert len(lines) == 3 and all(
        "successful" in line and "run-up right" in line for line in lines
    )
    rows = list(csv.DictReader(io.StringIO(out_csv.read_text())))
    assert [float(r["run.duration"]) for r in rows] == [0.02, 0.03, 0.04]
    code = tsunami2d_main(["sweep", str(path), "--server", server.url, "-p", "run.nope=1"])
    assert code == 2 and "run.nope" in capsys.readouterr().err
    assert out_png.read_bytes()[:4] == b"\x89PNG"
