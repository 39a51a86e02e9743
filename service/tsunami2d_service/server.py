"""Serving the app under uvicorn with timeouts, so that slow or stalled clients cannot pin
connections.

uvicorn itself bounds only the idle time of a kept-alive connection (``timeout_keep_alive``)
and the size of a request head (``h11_max_incomplete_event_size``). A client that opens a
connection and sends nothing, or half a request head, holds it for as long as it likes, and one
that stalls in its body holds a worker thread's request too. So:

* :class:`HeadTimeoutProtocol` (uvicorn's h11 protocol) closes a connection whose request head
  is not complete ``header_timeout`` seconds after the connection opened or after the first
  bytes of a further request on a kept-alive connection (a bare ``408`` goes first);
* :class:`~tsunami2d_service.middleware.BodyTimeout` answers 408 problem+json (and closes) when
  the whole body has not arrived ``body_timeout`` seconds after the head.
"""

from __future__ import annotations

import asyncio
from typing import Any

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from .settings import Settings

_TIMEOUT_408 = b"HTTP/1.1 408 Request Timeout\r\nConnection: close\r\nContent-Length: 0\r\n\r\n"


class HeadTimeoutProtocol(H11Protocol):
    """uvicorn's h11 protocol with a deadline for each request head (``head_timeout``, set on
    the subclass that :func:`uvicorn_config` makes)."""

    head_timeout: float = 10.0
    _head_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._watch_head()  # a connection that sends nothing at all is timed too

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        self._watch_head()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._watch_head()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm_head()
        super().connection_lost(exc)

    def _watch_head(self) -> None:
        # IDLE: no complete request head yet. Between requests on a kept-alive connection the
        # keep-alive timer runs instead; it is cancelled by the first byte of the next request,
        # which is when this one starts.
        waiting = self.conn.their_state is h11.IDLE and not self.transport.is_closing()
        if waiting and self.timeout_keep_alive_task is None:
            if self._head_timer is None:
                self._head_timer = self.loop.call_later(self.head_timeout, self._head_expired)
        else:
            self._disarm_head()

    def _disarm_head(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_expired(self) -> None:
        self._head_timer = None
        if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
            self.transport.write(_TIMEOUT_408)
            self.transport.close()


def uvicorn_config(app: Any, settings: Settings, **options: Any) -> uvicorn.Config:
    """The uvicorn configuration of ``app`` with the settings' timeouts and head size limit
    (``options``: host, port, log_level, ... passed on to ``uvicorn.Config``)."""
    protocol = type(
        "HeadTimeoutProtocol", (HeadTimeoutProtocol,), {"head_timeout": settings.header_timeout}
    )
    return uvicorn.Config(
        app,
        http=protocol,
        timeout_keep_alive=settings.keep_alive_timeout,  # type: ignore[arg-type]
        h11_max_incomplete_event_size=settings.max_header_bytes,
        **options,
    )
