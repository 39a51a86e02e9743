"""Helpers of the client tests: one test body drives either client.

A test is an ``async`` function that calls the client through a :class:`Mode`:
``await mode(client.submit, scene)`` awaits the coroutine of an :class:`AsyncClient`, or runs
the blocking method of a :class:`Client` in a worker thread. The blocking client reaches the
in-process app (which lives on the test's event loop) through :class:`PortalTransport`.
"""

from __future__ import annotations

import functools
import pathlib
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

import anyio.from_thread
import anyio.to_thread
import httpx
from svc_helpers import GateExecutor, running_app

from tsunami2d_client import AsyncClient, Client
from tsunami2d_service.settings import Settings

BASE = "http://testserver"


class PortalTransport(httpx.BaseTransport):
    """A blocking transport into an ASGI app on the test's event loop: each request is sent
    through ``httpx.ASGITransport`` from the worker thread the blocking client runs in."""

    def __init__(self, app: Any) -> None:
        self.inner = httpx.ASGITransport(app=app)

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        async def send() -> httpx.Response:
            response = await self.inner.handle_async_request(request)
            content = await response.aread()
            return httpx.Response(
                response.status_code, headers=response.headers, content=content, request=request
            )

        return anyio.from_thread.run(send)


class Mode:
    """``sync`` or ``async``: which client a test drives, and how it calls it."""

    def __init__(self, name: str) -> None:
        self.name = name

    @property
    def is_async(self) -> bool:
        return self.name == "async"

    def __repr__(self) -> str:
        return self.name

    async def __call__(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        if self.is_async:
            return await fn(*args, **kwargs)
        return await anyio.to_thread.run_sync(functools.partial(fn, *args, **kwargs))

    def client(
        self, base_url: str = BASE, *, handler: Callable[..., Any] | None = None, **options: Any
    ) -> Client | AsyncClient:
        """A client of ``base_url``; with ``handler``, answered by an ``httpx.MockTransport``."""
        transport = None if handler is None else httpx.MockTransport(handler)
        if self.is_async:
            return AsyncClient(base_url, transport=transport, **options)
        return Client(base_url, transport=transport, **options)

    def app_client(self, app: Any, **options: Any) -> Client | AsyncClient:
        """A client of the in-process app ``app`` (its lifespan already running)."""
        if self.is_async:
            return AsyncClient(BASE, transport=httpx.ASGITransport(app=app), **options)
        return Client(BASE, transport=PortalTransport(app), **options)

    async def close(self, client: Client | AsyncClient) -> None:
        await self(client.close)


#: The in-process service: no worker warm-up (jobs run in threads), quick polling.
FAST = {"numba_threads": 1, "warm_up": False, "poll_interval": 0.05, "progress_interval": 0.05}


def settings_for(tmp_path: pathlib.Path, **overrides: Any) -> Settings:
    """Settings of an in-process service with its data under ``tmp_path``."""
    return Settings(**{"data_dir": tmp_path / "data", **FAST, **overrides})


@asynccontextmanager
async def app_session(
    mode: Mode, settings: Settings, executor: Any = None, **options: Any
) -> AsyncIterator[tuple[Client | AsyncClient, Any]]:
    """The service app in process, with its lifespan, and a client of it."""
    async with running_app(settings, executor or GateExecutor(open=True)) as (_, app):
        client = mode.app_client(app, **options)
        try:
            yield client, app
        finally:
            await mode.close(client)
