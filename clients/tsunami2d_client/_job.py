"""What :class:`~tsunami2d_client.Job` and :class:`~tsunami2d_client.AsyncJob` share: the
job's last known statusInfo and its fields."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from ._ops import FINISHED


def _time(value: Any) -> datetime | None:
    if not isinstance(value, str):
        return None
    try:  # RFC 3339 with "Z" (fromisoformat takes "Z" only from Python 3.11 on)
        return datetime.fromisoformat(value.replace("Z", "+00:00"))
    except ValueError:
        return None


class JobInfo:
    """A job as last seen: the fields of its statusInfo (``refresh()`` and ``wait()`` update
    them; ``raw`` is the whole document)."""

    def __init__(self, info: dict[str, Any]) -> None:
        self.raw: dict[str, Any] = info

    def _update(self, info: dict[str, Any]) -> None:
        self.raw = info

    @property
    def id(self) -> str:
        """The job id (a UUID made by the service)."""
        return str(self.raw["jobID"])

    @property
    def status(self) -> str:
        """``accepted``, ``running``, ``successful``, ``failed`` or ``dismissed``."""
        return str(self.raw.get("status", "unknown"))

    @property
    def progress(self) -> int:
        """0-100, from the engine's own progress (a running job shows at most 99)."""
        return int(self.raw.get("progress") or 0)

    @property
    def message(self) -> str:
        """The service's message: phase, simulated time, step and ETA while running."""
        return str(self.raw.get("message") or "")

    @property
    def done(self) -> bool:
        """True once the job is successful, failed or dismissed."""
        return self.status in FINISHED

    @property
    def successful(self) -> bool:
        return self.status == "successful"

    @property
    def created(self) -> datetime | None:
        return _time(self.raw.get("created"))

    @property
    def started(self) -> datetime | None:
        return _time(self.raw.get("started"))

    @property
    def finished(self) -> datetime | None:
        return _time(self.raw.get("finished"))

    @property
    def updated(self) -> datetime | None:
        return _time(self.raw.get("updated"))

    @property
    def exception(self) -> dict[str, Any] | None:
        """The problem document of a failed job, with the engine's ``diagnosis``."""
        value = self.raw.get("exception")
        return value if isinstance(value, dict) else None

    @property
    def estimate(self) -> dict[str, Any] | None:
        """The service's cost estimate made at submission (discs, time step, steps ...)."""
        value = self.raw.get("estimate")
        return value if isinstance(value, dict) else None

    @property
    def reused_result(self) -> bool:
        """True when the service reused the result of an identical scene run earlier."""
        return bool(self.raw.get("reusedResult", False))

    @property
    def attempt(self) -> int:
        """Which run of the job this is (above 1 after a restart of the service)."""
        return int(self.raw.get("attempt", 1))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(id={self.id!r}, status={self.status!r}, "
            f"progress={self.progress})"
        )
