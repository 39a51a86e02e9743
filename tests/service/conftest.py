"""Fixtures of the service tests (the helpers are in svc_helpers.py)."""

from __future__ import annotations

import pathlib
from collections.abc import Iterator

import pytest
from svc_helpers import Server

from tsunami2d_service.settings import Settings


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


@pytest.fixture
def settings(tmp_path: pathlib.Path) -> Settings:
    """One worker, one Numba thread, fast polling; no warm-up (jobs run in threads)."""
    return Settings(
        data_dir=tmp_path / "data",
        workers=1,
        numba_threads=1,
        warm_up=False,
        poll_interval=0.05,
        progress_interval=0.05,
        cancel_poll_interval=0.02,
    )


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A real ``tsunami2d serve`` on 127.0.0.1, shared by a test module."""
    srv = Server(tmp_path_factory.mktemp("e2e") / "data").start()
    yield srv
    srv.stop()
