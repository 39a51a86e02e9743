"""A bounded fuzz run of the OpenAPI document (issue 25, "Checks that stay"): schemathesis
generates requests from ``/openapi.json`` and sends them to the app (its lifespan running,
jobs held at a gate so that nothing is computed); every response must be no server error,
have a documented status code and media type, declared headers and a body that conforms to
its schema. Fixed seed, a few examples per operation, a time budget of about 20 s in all.
Skipped where schemathesis is not installed (it is in the dev extra)."""

from __future__ import annotations

import pathlib
import tempfile
import time
import warnings
from collections.abc import Iterator
from typing import Any

import pytest

schemathesis = pytest.importorskip("schemathesis")

from hypothesis import HealthCheck, seed, settings  # noqa: E402

with warnings.catch_warnings():  # Starlette's note that it prefers httpx2 to httpx
    warnings.simplefilter("ignore", DeprecationWarning)
    from starlette.testclient import TestClient
from svc_helpers import GateExecutor  # noqa: E402

from tsunami2d_service.app import create_app  # noqa: E402
from tsunami2d_service.settings import Settings  # noqa: E402

#: Seconds for the whole run; operations after it are skipped, not failed.
BUDGET = 20.0
_started: list[float] = []

# The schema is loaded when the module is collected, so the app is made then; its lifespan
# (the job store, the scheduler) runs only while the tests run (the fixture).
_DATA = tempfile.TemporaryDirectory(prefix="tsunami2d-fuzz-")
APP = create_app(
    Settings(data_dir=pathlib.Path(_DATA.name) / "data", workers=1, numba_threads=1,
             warm_up=False),
    executor=GateExecutor(),  # submitted jobs are held: nothing is computed
)  # fmt: skip
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module")
def live_app() -> Iterator[Any]:
    with TestClient(APP):  # runs the lifespan: app.state.services is set meanwhile
        yield APP
    _DATA.cleanup()


CHECKS = [
    schemathesis.checks.not_a_server_error,
    schemathesis.checks.status_code_conformance,
    schemathesis.checks.content_type_conformance,
    schemathesis.checks.response_headers_conformance,
    schemathesis.checks.response_schema_conformance,
]


@schema.parametrize()
@seed(25)
@settings(
    max_examples=50,
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
    database=None,
)
def test_fuzz_the_openapi_document(case: Any, live_app: Any) -> None:
    if not _started:
        _started.append(time.monotonic())
    if time.monotonic() - _started[0] > BUDGET:
        pytest.skip(f"fuzz time budget of {BUDGET:g} s used up")
    case.call_and_validate(checks=CHECKS)
