"""The sweep process ``tsunami2d-sweep`` in-process (jobs run in threads): grid validation
(422 with locations), the points, the table (JSON, CSV), the plot, dismissal."""

from __future__ import annotations

import csv
import io
from typing import Any

import pytest
from svc_helpers import GateExecutor, box, running_app, wait_status

from tsunami2d_service.settings import Settings
from tsunami2d_service.sweep import parse_grid, resolve

pytestmark = pytest.mark.anyio

SWEEP = "/processes/tsunami2d-sweep/execution"


def sweep_body(grid: Any, scene: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"inputs": {"scene": scene if scene is not None else box(), "grid": grid}}


def test_paths_resolve_by_key_index_and_name() -> None:
    scene = {"bodies": [{"name": "water", "fill": {"radius": 0.01}}], "run": {"duration": 1}}
    assert resolve(scene, "run.duration")[0]
    assert resolve(scene, "bodies.0.fill.radius")[0]
    assert resolve(scene, "bodies.water.fill.radius")[0]
    ok, why = resolve(scene, "bodies.rock.fill.radius")
    assert not ok and "rock" in why
    grid = parse_grid({"run.duration": {"start": 1, "stop": 2, "num": 3}}, scene)
    assert grid.values == [[1.0, 1.5, 2.0]]
    grid = parse_grid(
        {"run.duration": {"start": 0.1, "stop": 0.3, "step": 0.1}, "x": [1]}, {"x": 0, **scene}
    )
    assert grid.size == 3 and len(grid.points()) == 3


@pytest.mark.parametrize(
    ("grid", "loc"),
    [
        ({}, ["inputs", "grid"]),
        ({"run.duration": []}, ["inputs", "grid", "run.duration"]),
        ({"run.no_such_field": [1.0]}, ["inputs", "grid", "run.no_such_field"]),
        ({"bodies.7.fill.radius": [0.01]}, ["inputs", "grid", "bodies.7.fill.radius"]),
        ({"run.duration": {"start": 1, "stop": 2}}, ["inputs", "grid", "run.duration"]),
        ({"run.duration": 3}, ["inputs", "grid", "run.duration"]),
        ([1, 2], ["inputs", "grid"]),
    ],
)
async def test_bad_grids_are_422_with_their_location(
    settings: Settings, grid: Any, loc: list[str]
) -> None:
    async with running_app(settings) as (c, _app):
        r = await c.post(SWEEP, json=sweep_body(grid))
        assert r.status_code == 422, r.text
        assert loc in [e["loc"] for e in r.json()["errors"]], r.json()
        assert (await c.get("/jobs")).json()["numberReturned"] == 0  # nothing was queued
        assert (await c.get("/health")).status_code == 200  # and the service is fine


async def test_a_point_with_an_invalid_scene_is_422_naming_the_point(settings: Settings) -> None:
    async with running_app(settings) as (c, _app):
        r = await c.post(SWEEP, json=sweep_body({"run.duration": [0.05, -1.0]}))
        assert r.status_code == 422, r.text
        doc = r.json()
        assert "point 1" in doc["detail"]
        assert any(e["loc"][:2] == ["inputs", "scene"] for e in doc["errors"])
        r = await c.post(SWEEP, json={"inputs": {"grid": {"run.duration": [1.0]}}})
        assert r.status_code == 422 and ["inputs", "scene"] in [
            e["loc"] for e in r.json()["errors"]
        ]


async def test_too_many_points_is_422(settings: Settings) -> None:
    settings.max_sweep_points = 3
    async with running_app(settings) as (c, _app):
        r = await c.post(
            SWEEP, json=sweep_body({"run.duration": {"start": 0.01, "stop": 0.05, "num": 4}})
        )
        assert r.status_code == 422
        assert r.json()["limit"] == {"name": "max_sweep_points", "value": 4, "maximum": 3}


async def test_sweep_end_to_end_in_process(settings: Settings) -> None:
    grid = {"run.duration": [0.03, 0.05], "materials.water.density": [900.0, 1000.0]}
    async with running_app(settings, GateExecutor(workers=2, open=True)) as (c, _app):
        r = await c.post(SWEEP, json=sweep_body(grid), headers={"Idempotency-Key": "sw-1"})
        assert r.status_code == 201, r.text
        sweep_id = r.json()["jobID"]
        assert r.json()["processID"] == "tsunami2d-sweep"
        assert r.json()["estimate"]["points"] == 4
        again = await c.post(SWEEP, json=sweep_body(grid), headers={"Idempotency-Key": "sw-1"})
        assert again.status_code == 200 and again.json()["jobID"] == sweep_id
        done = await wait_status(c, sweep_id, ("successful", "failed"), timeout=120)
        assert done["status"] == "successful", done
        assert done["progress"] == 100 and "4 of 4 points successful" in done["message"]
        links = (await c.get(f"/jobs/{sweep_id}/results")).json()
        assert set(links) == {"sweep", "sweep-plot"}
        table = (await c.get(f"/jobs/{sweep_id}/results/sweep")).json()
        points = table["points"]
        assert [p["parameters"] for p in points] == [
            {"run.duration": d, "materials.water.density": rho}
            for d in (0.03, 0.05)
            for rho in (900.0, 1000.0)
        ]
        for p in points:
            child = (await c.get(f"/jobs/{p['jobID']}")).json()
            assert child["status"] == "successful"
            assert child["sweep"] == {
                "jobID": sweep_id,
                "point": p["point"],
                "parameters": p["parameters"],
            }
            runup = (await c.get(f"/jobs/{p['jobID']}/results/runup")).json()
            assert p["runup"]["right"]["max_elevation"] == runup["shores"]["right"]["max_elevation"]
            walls = (await c.get(f"/jobs/{p['jobID']}/results/wall-forces")).json()
            peak = walls["structures"]["right"]["peak_normal_force"]["value"]
            assert p["walls"]["right"]["peak_normal_force"] == peak
        # The lighter water loads the right wall less at the same duration.
        assert (
            points[0]["walls"]["floor"]["peak_normal_force"]
            < points[1]["walls"]["floor"]["peak_normal_force"]
        )
        text = (await c.get(f"/jobs/{sweep_id}/results/sweep?format=csv")).text
        rows = list(csv.DictReader(io.StringIO(text)))
        assert len(rows) == 4 and rows[0]["run.duration"] == "0.03"
        assert float(rows[1]["right.max_runup_m"]) == points[1]["runup"]["right"]["max_elevation"]
        png = await c.get(f"/jobs/{sweep_id}/results/sweep-plot")
        assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
        # A single-run output route on a sweep is a 404, not a crash.
        assert (await c.get(f"/jobs/{sweep_id}/results/runup")).status_code == 404
        listed = (await c.get("/jobs", params={"processID": "tsunami2d-sweep"})).json()
        assert [j["jobID"] for j in listed["jobs"]] == [sweep_id]
        # Dismissing the sweep dismisses its points and deletes their results.
        gone = await c.delete(f"/jobs/{sweep_id}")
        assert gone.json()["status"] == "dismissed"
        for p in points:
            assert (await c.get(f"/jobs/{p['jobID']}")).json()["status"] == "dismissed"
            assert (await c.get(f"/jobs/{p['jobID']}/results/runup")).status_code == 404


async def test_dismissing_a_running_sweep_stops_its_points(settings: Settings) -> None:
    gate = GateExecutor(workers=1)  # held: the points stay queued or held
    async with running_app(settings, gate) as (c, _app):
        r = await c.post(SWEEP, json=sweep_body({"run.duration": [0.02, 0.03, 0.04]}))
        sweep_id = r.json()["jobID"]
        assert (await c.delete(f"/jobs/{sweep_id}")).json()["status"] == "dismissed"
        gate.release()
        jobs = (await c.get("/jobs", params={"processID": "tsunami2d"})).json()["jobs"]
        assert len(jobs) == 3
        for j in jobs:
            doc = await wait_status(c, j["jobID"], ("dismissed",), timeout=30)
            assert doc["status"] == "dismissed"
        assert (await c.get(f"/jobs/{sweep_id}")).json()["status"] == "dismissed"
