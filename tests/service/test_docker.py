"""The container for real: build docker/Dockerfile on the Debian base of docker/make-base.sh,
run it as in production (non-root, read-only root filesystem, a data volume, a tmpfs for /tmp)
and run the seed case through the API with the Python client.

Skipped, in well under a second, where there is no docker client, no daemon answering, or no
base image (docs/service.md "Container": `docker/make-base.sh` makes it). The first build
downloads the project's dependencies from the package registries (minutes); later ones reuse
the cached layers up to the first changed file.
"""

from __future__ import annotations

import math
import os
import pathlib
import shutil
import subprocess
import time
import uuid
from collections.abc import Iterator

import httpx
import pytest
from svc_helpers import ROOT, seed

from tsunami2d_client import Client

pytestmark = pytest.mark.slow

BASE = os.environ.get("TSUNAMI2D_DOCKER_BASE", "tsunami2d-base:bookworm")
TAG = "tsunami2d-service:test"
DOCKER = shutil.which("docker")


def _docker(*args: str, timeout: float = 60.0, check: bool = True) -> str:
    assert DOCKER is not None
    done = subprocess.run(
        [DOCKER, *args], capture_output=True, text=True, timeout=timeout, check=False
    )
    if check and done.returncode != 0:
        raise AssertionError(f"docker {' '.join(args)}: exit {done.returncode}\n{done.stderr}")
    return done.stdout.strip()


def _why_skip() -> str | None:
    if DOCKER is None:
        return "no docker client"
    try:
        info = subprocess.run(
            [DOCKER, "version", "--format", "{{.Server.Version}}"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired):
        return "the docker daemon does not answer"
    if info.returncode != 0 or not info.stdout.strip():
        return "no docker daemon running"
    image = subprocess.run(
        [DOCKER, "image", "inspect", BASE], capture_output=True, timeout=10, check=False
    )
    if image.returncode != 0:
        return f"no base image {BASE} (docker/make-base.sh makes it)"
    return None


_skip = _why_skip()
if _skip is not None:
    pytest.skip(_skip, allow_module_level=True)


@pytest.fixture(scope="module")
def image() -> str:
    t0 = time.perf_counter()
    done = subprocess.run(
        ["sh", str(ROOT / "docker" / "build.sh"), TAG, BASE],
        capture_output=True,
        text=True,
        timeout=1800,
        check=False,
    )
    assert done.returncode == 0, (
        f"docker/build.sh failed:\n{done.stdout[-3000:]}{done.stderr[-5000:]}"
    )
    print(f"image {TAG} built in {time.perf_counter() - t0:.0f} s")
    return TAG


@pytest.fixture(scope="module")
def container(image: str) -> Iterator[tuple[str, str]]:
    """The service in its container as deployed: returns (container id, base URL)."""
    name = f"tsunami2d-test-{uuid.uuid4().hex[:8]}"
    volume = _docker("volume", "create", f"{name}-data")
    cid = _docker(
        "run", "-d", "--init", "--name", name,
        "--read-only", "--tmpfs", "/tmp", "-v", f"{volume}:/data",
        "--cap-drop", "ALL", "--security-opt", "no-new-privileges",
        "-p", "127.0.0.1::8000",
        "-e", "TSUNAMI2D_WORKERS=1", "-e", "TSUNAMI2D_NUMBA_THREADS=1",
        image,
    )  # fmt: skip
    try:
        port = _docker("port", cid, "8000/tcp").splitlines()[0].rsplit(":", 1)[1]
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 180
        while True:
            try:
                if httpx.get(f"{url}/health", timeout=5).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            state = _docker("inspect", "-f", "{{.State.Running}}", cid)
            if state != "true" or time.monotonic() > deadline:
                logs = _docker("logs", cid, check=False)
                raise AssertionError(f"the service did not come up (running={state}):\n{logs}")
            time.sleep(1)
        yield cid, url
    finally:
        _docker("stop", "-t", "20", cid, timeout=60, check=False)
        print(_docker("logs", "--tail", "30", cid, check=False))
        _docker("rm", "-f", cid, check=False)
        _docker("volume", "rm", "-f", volume, check=False)


def test_runs_as_non_root_on_a_read_only_root(container: tuple[str, str]) -> None:
    cid, _ = container
    assert _docker("exec", cid, "id", "-u") != "0"
    ro = subprocess.run(
        [DOCKER or "docker", "exec", cid, "touch", "/opt/venv/x"],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert ro.returncode != 0 and "Read-only file system" in ro.stderr, ro.stderr
    # The data volume and the tmpfs are writable, and the warmed numba cache was copied there.
    _docker("exec", cid, "touch", "/data/.probe", "/tmp/.probe")
    assert _docker("exec", cid, "sh", "-c", "ls /tmp/numba-cache | head -1")


def test_seed_case_through_the_api(container: tuple[str, str], tmp_path: pathlib.Path) -> None:
    _, url = container
    # 12 s of the seed case (turn-on at most 5 s, no frames): the wave reaches the cliff at
    # about 11 s, so the wall force is not zero.
    with Client(url, timeout=30) as client:
        t0 = time.perf_counter()
        job = client.submit(seed(duration=12.0)).wait(timeout=900, progress=False)
        print(f"seed case (12 s simulated) in the container: {time.perf_counter() - t0:.1f} s")
        assert job.status == "successful"
        assert {"runup", "wall-forces", "hdf5"} <= set(job.outputs())

        shore = job.runup()["right_shore"]
        assert math.isfinite(shore.max_elevation) and shore.max_elevation >= 0
        assert len(shore.time) == len(shore.elevation) > 10

        cliff = job.wall_forces(series=True)["cliff"]
        assert cliff.peak_normal_force.value > 0
        assert 0 < cliff.peak_normal_force.time <= 12.0

        h5 = job.download(tmp_path)
        assert h5.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"
