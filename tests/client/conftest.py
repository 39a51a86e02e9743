"""Fixtures of the client tests. The app, the scenes and the real server come from the
service tests' own helpers (tests/service/svc_helpers.py), imported, not copied."""

from __future__ import annotations

import pathlib
import sys
from collections.abc import Iterator

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "service"))

from client_helpers import Mode, settings_for  # noqa: E402
from svc_helpers import Server  # noqa: E402

from tsunami2d_service.settings import Settings  # noqa: E402


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


@pytest.fixture(params=["sync", "async"])
def mode(request: pytest.FixtureRequest) -> Mode:
    """Each test that takes ``mode`` runs once with Client and once with AsyncClient."""
    return Mode(request.param)


@pytest.fixture
def sleeps(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """The pauses the clients ask for (retry backoff, polling), recorded instead of slept."""
    import tsunami2d_client._async as async_client
    import tsunami2d_client._sync as sync_client

    asked: list[float] = []

    async def no_async_sleep(seconds: float) -> None:
        asked.append(seconds)

    monkeypatch.setattr(sync_client, "_sleep", asked.append)
    monkeypatch.setattr(async_client, "_sleep", no_async_sleep)
    return asked


@pytest.fixture
def service_settings(tmp_path: pathlib.Path) -> Settings:
    return settings_for(tmp_path)


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A real ``tsunami2d serve`` (uvicorn, one spawn worker) on 127.0.0.1, for the session."""
    srv = Server(tmp_path_factory.mktemp("client-e2e") / "data").start()
    yield srv
    srv.stop()
