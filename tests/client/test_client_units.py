"""Scene input and local validation, result types, options, downloads and the import cost."""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys
from collections.abc import AsyncIterator, Iterator
from typing import Any

import httpx
import pytest
from client_helpers import Mode
from svc_helpers import BOX, box

import tsunami2d
import tsunami2d_client as t2c
from tsunami2d_client import _ops, _scenes
from tsunami2d_client.results import Gauges, Runup, WallForces

JOB = "8c0e8a3e-2f4b-4e0a-9a57-1f1b8f6a9d10"


def sent_scene(call: Any) -> dict[str, Any]:
    return dict(json.loads(call.content)["inputs"]["scene"])


def test_scene_as_dict_path_or_model(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "box.json"
    path.write_text(json.dumps(BOX))
    assert sent_scene(_ops.submit(BOX, True, None)) == BOX
    assert sent_scene(_ops.submit(path, True, None)) == BOX
    assert sent_scene(_ops.submit(str(path), True, None)) == BOX
    model = tsunami2d.parse_scene(BOX)
    dumped = sent_scene(_ops.submit(model, True, None))
    assert tsunami2d.parse_scene(dumped) == model
    with pytest.raises(t2c.Tsunami2DError, match="cannot read the scene file"):
        _ops.submit(tmp_path / "missing.json", True, None)
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(t2c.Tsunami2DError, match="no JSON object"):
        _ops.submit(tmp_path / "list.json", True, None)
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(t2c.Tsunami2DError, match="not valid JSON"):
        _ops.submit(tmp_path / "broken.json", True, None)
    with pytest.raises(TypeError):
        _ops.submit(42, True, None)


def test_local_validation_gives_the_service_locations() -> None:
    bad = box()
    bad["bodies"][0]["material"] = "nope"
    with pytest.raises(t2c.ValidationFailed) as err:
        _ops.submit(bad, True, None)
    exc = err.value
    assert exc.local and exc.status_code == 422 and exc.type == "/problems/invalid-scene"
    assert exc.locations == [("inputs", "scene", "bodies", 0, "material")]
    assert "bodies.0.material: unknown material 'nope'" in str(exc)
    _ops.submit(bad, True, False)  # validate=False: sent as it is
    nan = box(duration=math.nan)
    with pytest.raises(t2c.ValidationFailed, match="NaN"):
        _ops.submit(nan, True, False)


def test_validation_without_the_engine(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "tsunami2d.scene", None)  # import fails: "not installed"
    monkeypatch.setattr(_scenes, "_warned", False)
    bad = box()
    bad["bodies"][0]["material"] = "nope"
    with pytest.warns(t2c.ValidationSkipped, match="without local validation"):
        call = _ops.submit(bad, True, None)
    assert sent_scene(call) == bad  # the service will validate it
    with pytest.raises(t2c.Tsunami2DError, match="validate=True needs the engine"):
        _ops.submit(bad, True, True)


def test_importing_the_client_is_light() -> None:
    code = (
        "import sys, tsunami2d_client.cli; "
        "print(sorted(m for m in ('httpx', 'numpy', 'numba', 'tsunami2d') if m in sys.modules)); "
        "import tsunami2d_client as c; c.Client; "
        "print(sorted(m for m in ('httpx', 'numpy', 'numba', 'tsunami2d') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    registering, using = out.splitlines()
    assert registering == "[]"
    assert using == "['httpx', 'numpy']"  # no engine, no numba until a scene is validated


def test_results_with_nulls() -> None:
    runup = Runup.from_json(
        {
            "units": {"elevation": "m"},
            "shores": {
                "s": {"max_elevation": None, "time": [0, 1], "elevation": [None, 2.0]},
            },
        }
    )
    shore = runup["s"]
    assert math.isnan(shore.max_elevation) and math.isnan(shore.elevation[0])
    assert shore.elevation[1] == 2.0 and shore.inundation.size == 0
    assert len(runup) == 1 and dict(runup) == {"s": shore}
    gauges = Gauges.from_json({"x": [1, 2], "time": [], "elevation": []})
    assert gauges.elevation.shape == (0, 2)
    walls = WallForces.from_json({"structures": {"w": {"peak_normal_force": None}}})
    assert math.isnan(walls["w"].peak_normal_force.value)
    assert math.isnan(walls["w"].design_check.loaded_duration) and walls["w"].series is None


def test_options() -> None:
    with pytest.raises(ValueError, match="http"):
        t2c.Client("localhost:8000")
    with pytest.raises(ValueError):
        t2c.Client(max_retries=-1)
    with t2c.Client() as client:
        assert client.base_url in ("http://127.0.0.1:8000", client._options.base_url)
        assert repr(client).startswith("Client(base_url=")
    job = t2c.Job(client, {"jobID": JOB, "status": "failed", "created": "2026-12-12T18:41:27.603Z"})
    assert job.created is not None and job.created.year == 2026
    assert job.created.utcoffset() is not None and job.started is None
    assert job.done and not job.successful and job.attempt == 1
    assert repr(job) == f"Job(id={JOB!r}, status='failed', progress=0)"


class Flaky(httpx.SyncByteStream, httpx.AsyncByteStream):
    """A body that breaks after its first chunk the first time it is sent."""

    broke = False

    def __init__(self, body: bytes) -> None:
        self.body = body

    def chunks(self) -> Iterator[bytes]:
        yield self.body[:10]
        if not Flaky.broke:
            Flaky.broke = True
            raise httpx.ReadError("connection reset")
        yield self.body[10:]

    def __iter__(self) -> Iterator[bytes]:
        yield from self.chunks()

    async def __aiter__(self) -> AsyncIterator[bytes]:
        for chunk in self.chunks():
            yield chunk


@pytest.mark.anyio
async def test_download_streams_and_retries_a_broken_transfer(
    mode: Mode, sleeps: list[float], tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    body = bytes(range(256)) * 100
    monkeypatch.setattr(Flaky, "broke", False)

    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path.endswith("/results/hdf5"):
            return httpx.Response(200, stream=Flaky(body))
        return httpx.Response(200, json={"jobID": JOB, "status": "successful", "progress": 100})

    client = mode.client(handler=handler)
    try:
        job = await mode(client.jobs.get, JOB)
        target = tmp_path / "sub" / "r.h5"
        assert await mode(job.download, target) == target
        assert target.read_bytes() == body
        assert len(sleeps) == 1  # one retry after the reset
        assert [p.name for p in target.parent.iterdir()] == ["r.h5"]  # no .part left
    finally:
        await mode.close(client)


@pytest.mark.anyio
async def test_downloads_and_documents_are_checked_against_their_digest(
    mode: Mode, sleeps: list[float], tmp_path: pathlib.Path
) -> None:
    import base64
    import hashlib

    body = bytes(range(256)) * 100
    good = "sha-256=" + base64.b64encode(hashlib.sha256(body).digest()).decode()
    bad = "sha-256=" + base64.b64encode(hashlib.sha256(b"other").digest()).decode()
    announced = {"digest": bad}
    info = {"jobID": JOB, "status": "successful", "progress": 100}

    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path.endswith("/results/hdf5"):
            return httpx.Response(200, content=body, headers={"Digest": announced["digest"]})
        text = json.dumps(info).encode()
        digest = "sha-256=" + base64.b64encode(hashlib.sha256(text).digest()).decode()
        if request.url.path.endswith("/results"):
            digest = bad
        return httpx.Response(200, content=text, headers={"Digest": digest})

    client = mode.client(handler=handler)
    try:
        job = await mode(client.jobs.get, JOB)  # a document whose digest matches
        target = tmp_path / "r.h5"
        with pytest.raises(t2c.DigestMismatch, match="damaged in transfer"):
            await mode(job.download, target)
        assert list(tmp_path.iterdir()) == []  # neither the file nor its .part
        assert len(sleeps) == 2  # retried like a broken transfer first
        with pytest.raises(t2c.DigestMismatch):
            await mode(job.outputs)  # a JSON document is checked too
        announced["digest"] = good
        assert await mode(job.download, target) == target and target.read_bytes() == body
    finally:
        await mode.close(client)


def test_scene_file_histories_are_sent_inline() -> None:
    """A scene file naming a CSV history (examples/earthquake_reservoir.json) is loaded with
    the table inline: the service refuses file paths in requests. The CSV has a header line
    and 1001 rows t = 0 ... 10 s."""
    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "earthquake_reservoir.json"
    data = _scenes.load(path)
    d = data["disturbances"][0]
    assert "csv" not in d and len(d["table"]) == 1001
    assert d["table"][0] == [0.0, 0.0, 0.0] and d["table"][-1][0] == 10.0
