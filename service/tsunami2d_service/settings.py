"""Service settings, read from ``TSUNAMI2D_*`` environment variables (pydantic-settings).

Every field can be set as ``TSUNAMI2D_<FIELD>`` (e.g. ``TSUNAMI2D_DATA_DIR``,
``TSUNAMI2D_WORKERS``, ``TSUNAMI2D_API_KEYS="key1,key2"``) or passed to :class:`Settings`
directly; ``tsunami2d serve`` options override both.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

GIB = 1024**3
HOUR = 3600.0
DAY = 24 * HOUR


def cpu_count() -> int:
    """Cores this process may use (the affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class Settings(BaseSettings):
    """Configuration of one service instance."""

    model_config = SettingsConfigDict(env_prefix="TSUNAMI2D_", extra="ignore")

    data_dir: Path = Field(
        Path("tsunami2d-data"),
        description="Holds jobs.sqlite (the queue) and jobs/<job id>/ (one directory per job).",
    )
    workers: int = Field(1, ge=1, le=64, description="Worker processes running simulations.")
    numba_threads: int | None = Field(
        None, ge=1, description="Numba threads per worker (default: cores // workers, >= 1)."
    )
    max_discs: int = Field(200_000, ge=1, description="Largest scene accepted, in discs.")
    max_steps: int = Field(
        20_000_000, ge=1, description="Most time steps (turn-on + dynamic) a scene may need."
    )
    max_simulated_time: float = Field(
        600.0, gt=0, description="Longest run.duration accepted, simulated seconds."
    )
    max_request_bytes: int = Field(
        16 * 1024 * 1024, ge=1024, description="Largest request body accepted, bytes."
    )
    header_timeout: float = Field(
        10.0,
        gt=0,
        description="Seconds a connection may take to send a request's head (request line and "
        "headers) before the server closes it.",
    )
    body_timeout: float = Field(
        20.0,
        gt=0,
        description="Seconds a request's whole body may take to arrive (408 and the "
        "connection closed after that).",
    )
    keep_alive_timeout: float = Field(
        5.0, gt=0, description="Seconds an idle kept-alive connection stays open."
    )
    max_header_bytes: int = Field(
        16 * 1024, ge=1024, description="Largest request head (request line and headers), bytes."
    )
    max_queued_jobs_per_client: int = Field(
        20, ge=1, description="Unfinished (accepted + running) jobs one client may have."
    )
    api_keys: Annotated[list[SecretStr], NoDecode] = Field(
        default_factory=list,
        description="Bearer keys (comma-separated in the environment). Empty: no auth "
        "(for a single user on a trusted host); a value naming no key (',') is refused.",
    )
    progress_interval: float = Field(
        0.5, gt=0, description="Seconds between progress writes of a running job."
    )
    cancel_poll_interval: float = Field(
        0.25, gt=0, description="Seconds between a worker's looks at its job's cancel flag."
    )
    cancel_grace: float = Field(
        15.0,
        gt=0,
        description="Seconds a dismissed job may take to stop before its worker is "
        "killed (and replaced).",
    )
    reuse_results: bool = Field(
        True,
        description="An identical scene (same canonical JSON and engine version) reuses "
        "an earlier successful result instead of running again.",
    )
    restart_policy: Literal["rerun", "fail"] = Field(
        "rerun", description="Jobs found running at start-up: queue them again or fail them."
    )
    max_attempts: int = Field(
        2, ge=1, description="Runs a job may start (restarts included) before it is failed."
    )
    warm_up: bool = Field(
        True, description="Each worker runs two tiny scenes before taking jobs (JIT cache)."
    )
    poll_interval: float = Field(
        1.0, gt=0, description="Seconds between the scheduler's looks at the queue when idle."
    )
    executor: str = Field(
        "local",
        description="Where runs execute: 'local' (the embedded worker pool) or "
        "'dask://HOST:PORT' (a running dask scheduler; docs/dask.md).",
    )
    dask_connect_timeout: float = Field(
        10.0, gt=0, description="Seconds to wait for the Dask scheduler at start-up."
    )
    max_sweep_points: int = Field(
        500, ge=1, description="Most points (child jobs) one sweep may have."
    )
    max_result_bytes: int = Field(
        4 * GIB,
        ge=1,
        description="Largest result a job may write (HDF5 file and its JSON summaries, as "
        "estimated at admission), bytes.",
    )
    max_estimated_run_time: float = Field(
        6 * HOUR,
        gt=0,
        description="Longest run admitted, by the engine's estimate of its wall time (turn-on "
        "at its max_time), seconds.",
    )
    wall_time_limit: float = Field(
        12 * HOUR,
        gt=0,
        description="Wall time after which a running attempt is stopped and failed (its "
        "partial result kept), seconds.",
    )
    retention_max_age: float = Field(
        30 * DAY,
        ge=0,
        description="Finished jobs (and sweeps with their points) are deleted, rows and "
        "files, this many seconds after they finished; 0 keeps them.",
    )
    retention_max_bytes: int = Field(
        50 * GIB,
        ge=0,
        description="Disk quota of the result files (data_dir/jobs, bytes): beyond it the "
        "oldest finished jobs are deleted first; 0: no quota.",
    )
    retention_interval: float = Field(
        600.0, gt=0, description="Seconds between the scheduler's retention passes."
    )

    @field_validator("executor")
    @classmethod
    def _check_executor(cls, value: str) -> str:
        value = value.strip()
        if value == "local":
            return value
        for scheme in ("dask://", "tcp://", "tls://"):
            if value.startswith(scheme):
                host, _, port = value[len(scheme) :].rpartition(":")
                if host and port.isdigit() and 0 < int(port) < 65536:
                    return value
        raise ValueError("executor must be 'local' or 'dask://HOST:PORT'")

    @property
    def uses_dask(self) -> bool:
        return self.executor != "local"

    @field_validator("api_keys", mode="before")
    @classmethod
    def _split_keys(cls, value: object) -> object:
        if isinstance(value, str):
            keys = [k.strip() for k in value.split(",") if k.strip()]
            # Only the empty value means "no auth": one that was meant to hold keys but names
            # none (",", " ") must not silently open the service.
            if value and not keys:
                raise ValueError(
                    f"TSUNAMI2D_API_KEYS={value!r} names no key; give comma-separated keys, "
                    "or leave it empty (unset) to run without authentication"
                )
            return keys
        return value

    @property
    def threads_per_worker(self) -> int:
        """Numba threads each worker uses: the setting, else cores // workers (at least 1)."""
        if self.numba_threads is not None:
            return self.numba_threads
        return max(1, cpu_count() // self.workers)

    @property
    def db_path(self) -> Path:
        return self.data_dir / "jobs.sqlite"

    @property
    def jobs_dir(self) -> Path:
        return self.data_dir / "jobs"

    @property
    def auth_enabled(self) -> bool:
        return bool(self.api_keys)

    def key_owners(self) -> dict[str, str]:
        """API key -> owner id (a hash: keys themselves are never stored)."""
        return {k.get_secret_value(): owner_id(k.get_secret_value()) for k in self.api_keys}


ANONYMOUS = "anonymous"


def owner_id(key: str) -> str:
    """The stable, non-secret id of the client holding ``key``."""
    return "key-" + hashlib.sha256(key.encode()).hexdigest()[:16]
