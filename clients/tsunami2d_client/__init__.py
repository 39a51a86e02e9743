"""Python client of the Tsunami2D job service (docs/client.md).

::

    from tsunami2d_client import Client

    with Client("http://127.0.0.1:8000") as client:       # or $TSUNAMI2D_URL
        job = client.run("examples/reservoir_rockfall.json")  # submit, wait with a progress bar
        print(job.runup()["right_shore"].max_elevation)
        print(job.wall_forces()["cliff"].design_check)
        job.download("rockfall.h5")                            # tsunami2d.open_result() reads it

:class:`AsyncClient` has the same methods as coroutines. Errors are the classes of
:mod:`tsunami2d_client.errors`, all subclasses of :class:`Tsunami2DError`.

The names below are imported on first use (PEP 562): ``import tsunami2d_client`` imports
neither httpx nor numpy, so that registering the CLI commands with the engine's ``tsunami2d``
command costs nothing.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

if TYPE_CHECKING:
    from ._async import AsyncClient, AsyncJob, AsyncJobs, AsyncSweep
    from ._job import JobInfo
    from ._sync import Client, Job, Jobs, Sweep
    from .errors import (
        APIError,
        BadRequest,
        Conflict,
        ConnectionFailed,
        DigestMismatch,
        FieldError,
        JobDismissed,
        JobFailed,
        NotFound,
        RateLimited,
        RequestTooLarge,
        ResultNotReady,
        ServerError,
        Timeout,
        Tsunami2DError,
        Unauthorized,
        ValidationFailed,
        ValidationSkipped,
    )
    from .results import (
        DesignCheck,
        Energy,
        Gauges,
        Peak,
        Plan,
        PlanTerm,
        Runup,
        ShoreRunup,
        SweepPoint,
        SweepTable,
        WallForces,
        WallSeries,
        WallSummary,
    )

#: Public name -> the module that defines it (imported on first use).
_EXPORTS = {
    "APIError": ".errors",
    "AsyncClient": "._async",
    "AsyncJob": "._async",
    "AsyncJobs": "._async",
    "AsyncSweep": "._async",
    "BadRequest": ".errors",
    "Client": "._sync",
    "Conflict": ".errors",
    "ConnectionFailed": ".errors",
    "DesignCheck": ".results",
    "DigestMismatch": ".errors",
    "Energy": ".results",
    "FieldError": ".errors",
    "Gauges": ".results",
    "Job": "._sync",
    "Sweep": "._sync",
    "SweepPoint": ".results",
    "SweepTable": ".results",
    "JobDismissed": ".errors",
    "JobFailed": ".errors",
    "JobInfo": "._job",
    "Jobs": "._sync",
    "NotFound": ".errors",
    "Peak": ".results",
    "Plan": ".results",
    "PlanTerm": ".results",
    "RateLimited": ".errors",
    "RequestTooLarge": ".errors",
    "ResultNotReady": ".errors",
    "Runup": ".results",
    "ServerError": ".errors",
    "ShoreRunup": ".results",
    "Timeout": ".errors",
    "Tsunami2DError": ".errors",
    "Unauthorized": ".errors",
    "ValidationFailed": ".errors",
    "ValidationSkipped": ".errors",
    "WallForces": ".results",
    "WallSeries": ".results",
    "WallSummary": ".results",
}


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "APIError",
    "AsyncClient",
    "AsyncJob",
    "AsyncJobs",
    "AsyncSweep",
    "BadRequest",
    "Client",
    "Conflict",
    "ConnectionFailed",
    "DesignCheck",
    "DigestMismatch",
    "Energy",
    "FieldError",
    "Gauges",
    "Job",
    "JobDismissed",
    "JobFailed",
    "JobInfo",
    "Jobs",
    "NotFound",
    "Peak",
    "Plan",
    "PlanTerm",
    "RateLimited",
    "RequestTooLarge",
    "ResultNotReady",
    "Runup",
    "ServerError",
    "ShoreRunup",
    "Sweep",
    "SweepPoint",
    "SweepTable",
    "Timeout",
    "Tsunami2DError",
    "Unauthorized",
    "ValidationFailed",
    "ValidationSkipped",
    "WallForces",
    "WallSeries",
    "WallSummary",
    "__version__",
]
