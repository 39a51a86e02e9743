"""The sans-I/O core that :class:`~tsunami2d_client.Client` and
:class:`~tsunami2d_client.AsyncClient` share.

Everything a call does is written once, here and in :mod:`._ops`, as a *program*: a generator
that yields actions, :class:`Send` (an HTTP request) and :class:`Sleep` (a pause), receives the
outcome of each (an ``httpx.Response`` or the ``httpx.TransportError`` it raised) and returns
the call's result. The two clients only differ in how they carry out an action: ``Client`` with
``httpx.Client`` and ``time.sleep``, ``AsyncClient`` with ``httpx.AsyncClient`` and
``anyio.sleep``. Request building, retries with backoff, error mapping, response parsing and
the wait loop are therefore the same code for both.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import os
import random
from collections.abc import Callable, Generator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Generic, TypeVar

import httpx

from ._version import __version__
from .errors import (
    ConnectionFailed,
    DigestMismatch,
    Timeout,
    error_from_response,
    retry_after_seconds,
)

T = TypeVar("T")
TransportT = TypeVar("TransportT")

DEFAULT_URL = "http://127.0.0.1:8000"
#: 30 s for an answer (per read while streaming), 5 s to connect.
DEFAULT_TIMEOUT = httpx.Timeout(30.0, connect=5.0)
DEFAULT_MAX_RETRIES = 2
#: Statuses worth another try: rate limit, and a service (or its proxy) that is not ready.
RETRY_STATUSES = frozenset({429, 502, 503, 504})
#: Transport errors raised before the request left: any request may be retried after them.
NOT_SENT = (httpx.ConnectError, httpx.ConnectTimeout)
#: Idempotent by HTTP and by the service's contract (DELETE: "repeating it changes nothing").
IDEMPOTENT_METHODS = frozenset({"GET", "HEAD", "OPTIONS", "DELETE"})


@dataclass(frozen=True)
class Call(Generic[T]):
    """One API call: the request to send and how to read a successful answer."""

    method: str
    path: str
    parse: Callable[[httpx.Response], T]
    params: tuple[tuple[str, str | int], ...] = ()
    content: bytes | None = None
    headers: Mapping[str, str] = field(default_factory=dict)
    #: Stream a successful answer's body into this file instead of memory.
    save_to: Path | None = None

    @property
    def retry_safe(self) -> bool:
        """May the call be sent again after an unclear failure? GET and DELETE, and POST with
        an Idempotency-Key (the service answers a repeat with the job made the first time)."""
        return self.method in IDEMPOTENT_METHODS or "Idempotency-Key" in self.headers


@dataclass(frozen=True)
class Send:
    request: httpx.Request
    save_to: Path | None = None


@dataclass(frozen=True)
class Sleep:
    seconds: float


Action = Send | Sleep
Outcome = httpx.Response | httpx.TransportError
Program = Generator[Action, Outcome | None, T]


@dataclass(frozen=True)
class Options:
    """What a client was configured with (see :class:`~tsunami2d_client.Client`)."""

    base_url: str
    api_key: str | None
    timeout: httpx.Timeout
    max_retries: int
    #: Backoff: ``backoff * 2**attempt`` s, at most ``max_backoff``, less 0-25 % jitter.
    backoff: float = 0.5
    max_backoff: float = 8.0
    #: A Retry-After longer than this is not waited for: the error is raised at once.
    max_retry_after: float = 60.0

    @classmethod
    def resolve(
        cls,
        base_url: str | None,
        api_key: str | None,
        timeout: float | httpx.Timeout | None,
        max_retries: int,
    ) -> Options:
        url = base_url or os.environ.get("TSUNAMI2D_URL") or DEFAULT_URL
        if not url.startswith(("http://", "https://")):
            raise ValueError(f"base_url must start with http:// or https://, not {url!r}")
        key = api_key if api_key is not None else os.environ.get("TSUNAMI2D_API_KEY")
        if max_retries < 0:
            raise ValueError("max_retries must be 0 or more")
        return cls(
            base_url=url.rstrip("/"),
            api_key=key or None,
            timeout=timeout if isinstance(timeout, httpx.Timeout) else httpx.Timeout(timeout),
            max_retries=max_retries,
        )

    def request(self, call: Call[T]) -> httpx.Request:
        """The request of ``call``, built once and sent as it is on every retry (so a POST
        carries the same Idempotency-Key each time)."""
        headers = {
            "Accept": "application/json, application/problem+json",
            "User-Agent": f"tsunami2d-client/{__version__} httpx/{httpx.__version__}",
        }
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        if call.content is not None:
            headers["Content-Type"] = "application/json"
        headers.update(call.headers)
        return httpx.Request(
            call.method,
            self.base_url + call.path,
            params=list(call.params),
            content=call.content,
            headers=headers,
            extensions={"timeout": self.timeout.as_dict()},
        )

    def backoff_delay(self, attempt: int) -> float:
        """Seconds before retry ``attempt + 1``: exponential, capped, with jitter."""
        return min(self.backoff * 2.0**attempt, self.max_backoff) * (1.0 - 0.25 * random.random())

    def retry_delay(self, call: Call[T], outcome: Outcome, attempt: int) -> float | None:
        """Seconds to wait before trying ``call`` again, or None not to retry."""
        if attempt >= self.max_retries:
            return None
        if isinstance(outcome, httpx.TransportError):
            if call.retry_safe or isinstance(outcome, NOT_SENT):
                return self.backoff_delay(attempt)
            return None
        if outcome.status_code not in RETRY_STATUSES or not call.retry_safe:
            return None
        after = retry_after_seconds(outcome.headers)
        if after is None:
            return self.backoff_delay(attempt)
        return after if after <= self.max_retry_after else None


class BodyDigestMismatch(httpx.TransportError):
    """A body that does not match its ``Digest``: retried like a broken transfer, then raised
    as :class:`~tsunami2d_client.errors.DigestMismatch`."""


def expected_digest(headers: httpx.Headers) -> bytes | None:
    """The SHA-256 a response announces: RFC 3230 ``Digest: sha-256=<base64>`` (what the
    service sends) or RFC 9530 ``Repr-Digest: sha-256=:<base64>:``; None if neither."""
    for name in ("digest", "repr-digest"):
        for item in headers.get(name, "").split(","):
            algorithm, _, value = item.strip().partition("=")
            if algorithm.lower() == "sha-256" and value:
                try:
                    return base64.b64decode(value.strip(":"), validate=True)
                except (binascii.Error, ValueError):
                    return b""  # announced but unreadable: matches nothing
    return None


def check_digest(response: httpx.Response, actual: bytes) -> None:
    """Raise :class:`BodyDigestMismatch` when a complete (200) body's SHA-256 ``actual`` is
    not the one its headers announce."""
    expected = expected_digest(response.headers)
    if response.status_code == 200 and expected is not None and expected != actual:
        raise BodyDigestMismatch(
            f"the body's SHA-256 is {base64.b64encode(actual).decode()}, the service announced "
            f"{base64.b64encode(expected).decode()} (damaged in transfer)"
        )


def finish(call: Call[T], outcome: Outcome) -> T:
    """The result of ``call`` from its last outcome, or the exception it maps to."""
    where = f"{call.method} {call.path}"
    if isinstance(outcome, BodyDigestMismatch):
        raise DigestMismatch(f"{where}: {outcome}") from outcome
    if isinstance(outcome, NOT_SENT):
        raise ConnectionFailed(
            f"cannot reach the Tsunami2D service ({where}): "
            f"{str(outcome) or type(outcome).__name__}; is it running at the base_url "
            "(TSUNAMI2D_URL)?"
        ) from outcome
    if isinstance(outcome, httpx.TimeoutException):
        raise Timeout(f"{where}: no answer in time ({type(outcome).__name__})") from outcome
    if isinstance(outcome, httpx.TransportError):
        raise ConnectionFailed(f"{where}: {type(outcome).__name__}: {outcome}") from outcome
    if not outcome.is_success:
        raise error_from_response(outcome)
    return call.parse(outcome)


def exchange(call: Call[T], options: Options) -> Program[T]:
    """Send ``call``, retrying where safe, and return its parsed result."""
    request = options.request(call)
    attempt = 0
    while True:
        outcome = yield Send(request, call.save_to)
        assert outcome is not None
        delay = options.retry_delay(call, outcome, attempt)
        if delay is None:
            return finish(call, outcome)
        attempt += 1
        yield Sleep(delay)


class Sink:
    """Where a download streams to: ``.<name>.part`` next to the target, renamed onto it when
    the body is complete, removed if the transfer fails (or its checksum, ``sha256``, does
    not match: :func:`check_digest` inside the ``with``)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.part = path.with_name(f".{path.name}.part")
        self.sha256 = hashlib.sha256()

    def __enter__(self) -> Sink:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.part, "wb")  # noqa: SIM115 (closed in __exit__)
        return self

    def write(self, chunk: bytes) -> None:
        self._fh.write(chunk)
        self.sha256.update(chunk)

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self._fh.close()
        if exc_type is None:
            os.replace(self.part, self.path)
        else:
            self.part.unlink(missing_ok=True)


class BaseClient(Generic[TransportT]):
    """What :class:`~tsunami2d_client.Client` and :class:`~tsunami2d_client.AsyncClient`
    share: their arguments (see ``Client``) resolved into :class:`Options`; each subclass opens
    its own kind of httpx client in ``_connect``."""

    def __init__(
        self,
        base_url: str | None = None,
        api_key: str | None = None,
        *,
        timeout: float | httpx.Timeout | None = DEFAULT_TIMEOUT,
        max_retries: int = DEFAULT_MAX_RETRIES,
        transport: TransportT | None = None,
    ) -> None:
        self._options = Options.resolve(base_url, api_key, timeout, max_retries)
        self._connect(transport)

    def _connect(self, transport: TransportT | None) -> None:
        raise NotImplementedError

    @property
    def base_url(self) -> str:
        """The service's URL, as used (after the fallbacks)."""
        return self._options.base_url

    def __repr__(self) -> str:
        return f"{type(self).__name__}(base_url={self.base_url!r})"
