"""The outermost layer of every request: a request id and the catch-all for unexpected errors;
and a deadline for a request's body (:class:`BodyTimeout`).

Every response carries ``X-Request-ID``: the client's own value when it sent a sane one, else a
fresh one. Any exception that escapes a route becomes a problem+json 500 naming that id, and
its traceback is logged with it. The exception is *not* re-raised: Starlette's own error
middleware re-raises after answering, and uvicorn then closes the connection, so a client's
next request on a kept-alive connection would fail with ECONNRESET.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import uuid

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .problems import PROBLEM_JSON, REQUEST_TIMEOUT, Problem, internal_error

log = logging.getLogger("tsunami2d_service")

_HEADER = b"x-request-id"  # ASGI header names are lower case
_SANE_ID = re.compile(r"[A-Za-z0-9._:-]{1,128}")


def _incoming_id(scope: Scope) -> str | None:
    for name, value in scope.get("headers", ()):
        if name == _HEADER:
            text = value.decode("latin-1")
            return text if _SANE_ID.fullmatch(text) else None
    return None


class RequestContext:
    """ASGI middleware: request id on every HTTP response; unexpected errors as a 500."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rid = _incoming_id(scope) or uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = rid
        started = False

        async def send_with_id(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                headers = [(k, v) for k, v in message.get("headers", []) if k != _HEADER]
                headers.append((_HEADER, rid.encode()))
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        except Exception:
            log.exception(
                "unhandled error on %s %s (request id %s)",
                scope.get("method"),
                scope.get("path"),
                rid,
            )
            if started:  # half a response is out: nothing sound can follow it
                raise
            body = json.dumps(internal_error(rid).body(scope.get("path"))).encode()
            headers = [
                (b"content-type", PROBLEM_JSON.encode()),
                (b"content-length", str(len(body)).encode()),
            ]
            await send_with_id({"type": "http.response.start", "status": 500, "headers": headers})
            await send({"type": "http.response.body", "body": body})


class BodyTimeout:
    """ASGI middleware: a request's whole body must arrive within ``timeout`` seconds of its
    head, else the app's next read raises a 408 problem (with ``Connection: close``, so that
    the server drops the connection instead of waiting for the rest)."""

    def __init__(self, app: ASGIApp, timeout: float) -> None:
        self.app = app
        self.timeout = timeout

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.timeout
        body_done = False

        async def timed_receive() -> Message:
            nonlocal body_done
            if body_done:  # later reads wait for the disconnect: not timed
                return await receive()
            try:
                message = await asyncio.wait_for(receive(), max(0.0, deadline - loop.time()))
            except asyncio.TimeoutError:
                raise Problem(
                    408,
                    "Request timeout",
                    f"the request body did not arrive within {self.timeout:g} s "
                    "(TSUNAMI2D_BODY_TIMEOUT); send it at once",
                    type=REQUEST_TIMEOUT,
                    headers={"Connection": "close"},
                ) from None
            if message["type"] != "http.request" or not message.get("more_body", False):
                body_done = True
            return message

        await self.app(scope, timed_receive, send)
