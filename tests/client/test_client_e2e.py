"""The client, the CLI and the example against a real ``tsunami2d serve`` (uvicorn, one spawn
worker) on 127.0.0.1, started once for the session (the service tests' ``Server``)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import anyio
import numpy as np
import pytest
from client_helpers import Mode
from svc_helpers import ROOT, Server, box, free_port, seed

import tsunami2d
import tsunami2d_client as t2c
from tsunami2d.cli import main as tsunami2d_main

pytestmark = pytest.mark.anyio


async def test_run_the_seed_case(
    mode: Mode, server: Server, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    client = mode.client(server.url)
    try:
        scene = seed(duration=1.5)
        scene["name"] = f"seed-{mode}"  # a scene of its own: no reuse between the two modes
        job = await mode(client.run, scene, timeout=120)
        assert job.successful and not job.reused_result and job.progress == 100
        bar = capsys.readouterr().err
        assert f"job {job.id[:8]}" in bar and "100%" in bar
        runup = (await mode(job.runup))["right_shore"]
        cliff = (await mode(job.wall_forces))["cliff"]
        path = await mode(job.download, tmp_path / "seed.h5")
        res = tsunami2d.open_result(path)
        assert res.status == "complete"
        np.testing.assert_array_equal(runup.elevation, res.runup["right_shore"].elevation)
        assert runup.max_elevation == res.runup["right_shore"].max_elevation
        assert cliff.peak_normal_force.value == res.walls["cliff"].peak_normal[0]
        assert cliff.impulse_normal == pytest.approx(res.walls["cliff"].impulse_normal, rel=1e-12)
        assert job.id in [j.id for j in await mode(client.jobs.list, status="successful")]
    finally:
        await mode.close(client)


async def test_cancel_a_running_job(mode: Mode, server: Server) -> None:
    scene = seed(duration=30.0)
    scene["name"] = f"long-{mode}"
    scene["run"]["turn_on"]["max_time"] = 60.0
    scene["run"]["turn_on"]["energy_ratio"] = 1e-30  # never settles: a long turn-on
    client = mode.client(server.url)
    try:
        job = await mode(client.submit, scene)
        with anyio.fail_after(60):
            while (await mode(job.refresh)).progress < 1:
                await anyio.sleep(0.05)
        assert job.status == "running" and "turn-on" in job.message
        assert (await mode(job.cancel)).status == "dismissed"
        with pytest.raises(t2c.JobDismissed):
            await mode(job.wait, progress=False, timeout=10)
    finally:
        await mode.close(client)


async def test_unreachable_service(mode: Mode, sleeps: list[float]) -> None:
    client = mode.client(f"http://127.0.0.1:{free_port()}", max_retries=1)
    try:
        with pytest.raises(t2c.ConnectionFailed, match="is it running"):
            await mode(client.jobs.list)
        assert len(sleeps) == 1
    finally:
        await mode.close(client)


# -- the CLI (the engine's ``tsunami2d`` command, through the entry point) -------------------


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = tsunami2d_main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_submit_status_fetch_cancel(
    server: Server, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = seed(duration=1.5)
    scene["name"] = "seed-cli"
    path = tmp_path / "seed.json"
    path.write_text(json.dumps(scene))
    url = ("--server", server.url)

    code, out, err = cli(capsys, "submit", str(path), *url, "--wait", "--no-progress")
    assert code == 0, err
    job_id, *summary = out.splitlines()
    assert f"job {job_id} accepted" in err
    assert any(line.startswith("run-up right_shore") for line in summary)
    assert any(line.startswith("wall cliff") and "peak normal force" in line for line in summary)

    code, out, _ = cli(capsys, "status", job_id, *url)
    assert code == 0 and "status    successful (100 %)" in out
    code, out, _ = cli(capsys, "status", job_id, *url, "--json")
    assert json.loads(out)["jobID"] == job_id
    code, out, _ = cli(capsys, "status", *url, "--status", "successful")
    assert code == 0 and job_id in out

    out_dir = tmp_path / "fetched"
    code, out, err = cli(capsys, "fetch", job_id, *url, "--out", str(out_dir))
    assert code == 0, err
    names = {p.name for p in out_dir.iterdir()}
    assert {"status.json", "result.h5", "runup.csv", "wall-forces.csv", "gauges.csv"} <= names
    assert {"runup.png", "wall_forces.png", "gauges.png", "energy.png"} <= names
    assert tsunami2d.open_result(out_dir / "result.h5").status == "complete"
    assert (out_dir / "runup.csv").read_text().startswith("shore,time_s,elevation_m")
    assert set(out.split()) == {str(out_dir / n) for n in names}

    code, out, _ = cli(capsys, "cancel", job_id, *url)
    assert code == 0 and out.strip() == f"job {job_id} dismissed"
    code, _, err = cli(capsys, "fetch", job_id, *url, "--out", str(out_dir))
    assert code == 1 and "dismissed" in err
    code, _, err = cli(capsys, "status", "00000000-0000-4000-8000-000000000000", *url)
    assert code == 1 and "404 No such job" in err


def test_cli_errors(
    server: Server,
    tmp_path: pathlib.Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    bad = box()
    del bad["run"]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    monkeypatch.setenv("TSUNAMI2D_URL", server.url)  # the environment names the server
    code, out, err = cli(capsys, "submit", str(path))
    assert code == 2 and out == ""
    assert "422 Invalid scene" in err and "run: Field required" in err
    code, _, err = cli(capsys, "submit", str(tmp_path / "missing.json"))
    assert code == 1 and "cannot read the scene file" in err

    failing = box()
    del failing["elements"]
    failing["outputs"] = {}
    failing["domain"] = {"xmin": -0.1, "xmax": 0.3, "ymin": -0.02, "ymax": 0.3}
    failing["run"]["duration"] = 0.5  # the water falls out of the domain
    path.write_text(json.dumps(failing))
    code, out, err = cli(capsys, "submit", str(path), "--wait", "--no-progress")
    assert code == 3 and "Numerical instability" in err and '"quantity"' in err
    job_id = out.split()[0]
    code, out, err = cli(capsys, "fetch", job_id, "--out", str(tmp_path / "failed"))
    assert code == 3 and "fix" in out
    assert (tmp_path / "failed" / "result.h5").is_file()  # the partial file, for diagnosis

    monkeypatch.setenv("TSUNAMI2D_URL", f"http://127.0.0.1:{free_port()}")
    code, _, err = cli(capsys, "status", "--server", f"http://127.0.0.1:{free_port()}")
    assert code == 1 and "cannot reach the Tsunami2D service" in err


def test_console_script_and_example(server: Server, tmp_path: pathlib.Path) -> None:
    env = {**os.environ, "TSUNAMI2D_URL": server.url}
    listing = subprocess.run(
        [sys.executable, "-m", "tsunami2d_client", "status", "--json"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert listing.returncode == 0, listing.stderr
    assert isinstance(json.loads(listing.stdout), list)

    demo = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "client_demo.py"),
            "--duration",
            "1.5",
            "--out",
            str(tmp_path / "demo"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert demo.returncode == 0, demo.stderr
    assert "run-up right_shore: max elevation" in demo.stdout
    assert "cliff wall forces" in demo.stdout and "design check" in demo.stdout
    assert "100%" in demo.stderr  # the progress bar
    for name in ("reservoir_rockfall.h5", "runup.png", "cliff_forces.png", "gauges.png"):
        assert (tmp_path / "demo" / name).is_file(), name
