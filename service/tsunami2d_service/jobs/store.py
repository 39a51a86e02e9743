"""The job table: a durable SQLite database in WAL mode that is both the queue and the truth.

Contract
--------
* One row per job (``jobs``). ``status`` is one of ``accepted`` (queued), ``running``,
  ``successful``, ``failed``, ``dismissed``; the queue is the ``accepted`` rows in order of
  ``created``. Only :meth:`JobStore.claim` moves a job to ``running``, inside one
  ``BEGIN IMMEDIATE`` transaction, so two schedulers never take the same job.
* A run is identified by ``(id, attempt)``: every write of a worker (progress) and of the
  scheduler (the outcome) names the attempt and only lands while the row is still ``running``
  with that attempt. A stale worker (one that outlived a restart, or a dismissed job still
  stopping) therefore cannot overwrite anything, and learns from the refused write that it
  must stop: the row's status is the cancel flag.
* Every thread gets its own connection (``threading.local``); worker processes open their own.
  Connections are in autocommit mode with a busy timeout, WAL journal, ``synchronous=NORMAL``.
* Times are stored as POSIX seconds (UTC) and rendered as RFC 3339 by the routes.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

STATUSES = ("accepted", "running", "successful", "failed", "dismissed")
UNFINISHED = ("accepted", "running")
SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    owner TEXT NOT NULL,
    process_id TEXT NOT NULL,
    status TEXT NOT NULL,
    scene TEXT NOT NULL,
    scene_hash TEXT NOT NULL,
    engine_version TEXT NOT NULL,
    idempotency_key TEXT,
    request_hash TEXT,
    progress REAL NOT NULL DEFAULT 0,
    message TEXT NOT NULL DEFAULT '',
    created REAL NOT NULL,
    started REAL,
    finished REAL,
    updated REAL NOT NULL,
    attempt INTEGER NOT NULL DEFAULT 0,
    reused_from TEXT,
    error TEXT,
    estimate TEXT,
    outputs TEXT
);
CREATE UNIQUE INDEX IF NOT EXISTS jobs_idempotency
    ON jobs(owner, idempotency_key) WHERE idempotency_key IS NOT NULL;
CREATE INDEX IF NOT EXISTS jobs_queue ON jobs(status, created);
CREATE INDEX IF NOT EXISTS jobs_owner ON jobs(owner, created);
CREATE INDEX IF NOT EXISTS jobs_scene ON jobs(scene_hash, status);
"""

#: Columns added after the first schema (sweeps; the submitting client's address; a sweep
#: point's overrides of its sweep's base scene): added to an older table when it is opened.
_ADDED_COLUMNS = {
    "parent": "TEXT",
    "point": "INTEGER",
    "params": "TEXT",
    "client": "TEXT",
    "overrides": "TEXT",
    "damage": "TEXT",
}
_ADDED_INDEXES = "CREATE INDEX IF NOT EXISTS jobs_parent ON jobs(parent, point);"
#: The process whose rows the scheduler runs; other processes' rows (sweeps) are settled from
#: their children.
RUN_PROCESS = "tsunami2d"


@dataclass(frozen=True)
class Job:
    """One row of the job table."""

    id: str
    owner: str
    process_id: str
    status: str
    scene: str
    scene_hash: str
    engine_version: str
    idempotency_key: str | None
    request_hash: str | None
    progress: float
    message: str
    created: float
    started: float | None
    finished: float | None
    updated: float
    attempt: int
    reused_from: str | None
    error: dict[str, Any] | None
    estimate: dict[str, Any] | None
    outputs: list[str] | None
    parent: str | None = None  # the sweep a point belongs to
    point: int | None = None  # its index in the sweep
    params: dict[str, Any] | None = None  # its parameter values (dotted path -> value)
    client: str | None = None  # the submitter's address, kept when auth is off (its quota)
    # A sweep point's [keys, value] pairs on its sweep's base scene (``scene`` is then empty;
    # tsunami2d_service.sweep.job_scene rebuilds it); None: ``scene`` is the whole scene.
    overrides: list[Any] | None = None
    # Stored outputs found damaged when served: output id -> {file, why, detected (POSIX s)}.
    damage: dict[str, Any] | None = None

    @classmethod
    def from_row(cls, row: sqlite3.Row) -> Job:
        d = dict(row)
        for key in ("error", "estimate", "outputs", "params", "overrides", "damage"):
            d[key] = json.loads(d[key]) if d[key] is not None else None
        return cls(**d)

    @property
    def finished_ok(self) -> bool:
        return self.status == "successful"


class IdempotencyConflict(Exception):
    """An insert met an existing job with the same owner and Idempotency-Key."""

    def __init__(self, existing: Job) -> None:
        super().__init__(existing.id)
        self.existing = existing


def _dumps(value: Any) -> str | None:
    return None if value is None else json.dumps(value, allow_nan=False)


class JobStore:
    """The job table in ``db_path`` (created with its directory if missing)."""

    def __init__(self, db_path: str | Path, *, timeout: float = 30.0) -> None:
        self.path = Path(db_path)
        self.timeout = timeout
        self._local = threading.local()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        db = self._db()
        db.executescript(_SCHEMA)  # idempotent DDL; executescript commits by itself
        have = {str(r[1]) for r in db.execute("PRAGMA table_info(jobs)")}
        for column, kind in _ADDED_COLUMNS.items():
            if column not in have:
                try:
                    db.execute(f"ALTER TABLE jobs ADD COLUMN {column} {kind}")
                except sqlite3.OperationalError:  # another process added it meanwhile
                    pass
        db.executescript(_ADDED_INDEXES)
        db.execute(
            "INSERT OR IGNORE INTO meta (key, value) VALUES ('schema_version', ?)",
            (str(SCHEMA_VERSION),),
        )

    # -- connections --------------------------------------------------------------------------
    def _db(self) -> sqlite3.Connection:
        db: sqlite3.Connection | None = getattr(self._local, "db", None)
        if db is None:
            db = sqlite3.connect(
                self.path, timeout=self.timeout, isolation_level=None, check_same_thread=False
            )
            db.row_factory = sqlite3.Row
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")
            db.execute(f"PRAGMA busy_timeout={int(self.timeout * 1000)}")
            self._local.db = db
        return db

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """A write transaction taken at once (``BEGIN IMMEDIATE``)."""
        db = self._db()
        db.execute("BEGIN IMMEDIATE")
        try:
            yield db
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")

    def close(self) -> None:
        """Close this thread's connection (others close when their thread ends)."""
        db = getattr(self._local, "db", None)
        if db is not None:
            db.close()
            self._local.db = None

    def journal_mode(self) -> str:
        return str(self._db().execute("PRAGMA journal_mode").fetchone()[0])

    # -- reads --------------------------------------------------------------------------------
    def get(self, job_id: str, owner: str | None = None) -> Job | None:
        """The job, or None (also when ``owner`` is given and the job is someone else's)."""
        row = self._db().execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        if row is None or (owner is not None and row["owner"] != owner):
            return None
        return Job.from_row(row)

    def by_idempotency_key(self, owner: str, key: str) -> Job | None:
        row = (
            self._db()
            .execute("SELECT * FROM jobs WHERE owner = ? AND idempotency_key = ?", (owner, key))
            .fetchone()
        )
        return None if row is None else Job.from_row(row)

    def list_jobs(
        self,
        owner: str | None = None,
        statuses: Sequence[str] = (),
        limit: int = 100,
        offset: int = 0,
        process_ids: Sequence[str] = (),
    ) -> list[Job]:
        """Jobs newest first, optionally of one owner, some statuses and some processes."""
        where: list[str] = []
        args: list[Any] = []
        if process_ids:
            where.append(f"process_id IN ({','.join('?' * len(process_ids))})")
            args.extend(process_ids)
        if owner is not None:
            where.append("owner = ?")
            args.append(owner)
        if statuses:
            where.append(f"status IN ({','.join('?' * len(statuses))})")
            args.extend(statuses)
        sql = "SELECT * FROM jobs"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY created DESC, id LIMIT ? OFFSET ?"
        rows = self._db().execute(sql, (*args, limit, offset)).fetchall()
        return [Job.from_row(r) for r in rows]

    def count_unfinished(self, owner: str) -> int:
        row = (
            self._db()
            .execute(
                "SELECT COUNT(*) FROM jobs WHERE owner = ? AND status IN ('accepted', 'running') "
                "AND parent IS NULL",
                (owner,),
            )
            .fetchone()
        )
        return int(row[0])

    def counts(self) -> dict[str, int]:
        """Number of jobs per status (every status present, zero if none)."""
        out = dict.fromkeys(STATUSES, 0)
        for row in self._db().execute("SELECT status, COUNT(*) FROM jobs GROUP BY status"):
            out[row[0]] = int(row[1])
        return out

    def reusable(self, scene_hash: str, owner: str) -> Job | None:
        """The latest successful, undamaged job of an identical scene (same hash) of the same
        owner, if any: another owner's would tell that someone else ran this scene."""
        row = (
            self._db()
            .execute(
                "SELECT * FROM jobs WHERE scene_hash = ? AND owner = ? AND status = 'successful' "
                "AND damage IS NULL ORDER BY finished DESC LIMIT 1",
                (scene_hash, owner),
            )
            .fetchone()
        )
        return None if row is None else Job.from_row(row)

    def by_status(self, status: str, process_id: str | None = None) -> list[Job]:
        """Jobs in ``status`` (of one process, if given), oldest first."""
        if process_id is None:
            rows = self._db().execute(
                "SELECT * FROM jobs WHERE status = ? ORDER BY created", (status,)
            )
        else:
            rows = self._db().execute(
                "SELECT * FROM jobs WHERE status = ? AND process_id = ? ORDER BY created",
                (status, process_id),
            )
        return [Job.from_row(r) for r in rows]

    def children(self, parent: str) -> list[Job]:
        """The points of a sweep, in order."""
        rows = self._db().execute(
            "SELECT * FROM jobs WHERE parent = ? ORDER BY point, id", (parent,)
        )
        return [Job.from_row(r) for r in rows]

    def set_progress(self, job_id: str, progress: float, message: str) -> bool:
        """Progress of a running job whatever its attempt (a sweep, from its points)."""
        cur = self._db().execute(
            "UPDATE jobs SET progress = ?, message = ?, updated = ? "
            "WHERE id = ? AND status = 'running' AND (progress != ? OR message != ?)",
            (progress, message, time.time(), job_id, progress, message),
        )
        return cur.rowcount == 1

    def dismiss_children(self, parent: str) -> list[tuple[str, str]]:
        """Dismiss every point of a sweep: ``(job id, status before)`` of each changed one."""
        now = time.time()
        with self._tx() as db:
            rows = [
                (str(r[0]), str(r[1]))
                for r in db.execute(
                    "SELECT id, status FROM jobs WHERE parent = ? AND status != 'dismissed'",
                    (parent,),
                )
            ]
            db.execute(
                "UPDATE jobs SET status = 'dismissed', message = 'dismissed with its sweep', "
                "finished = ?, updated = ? WHERE parent = ? AND status != 'dismissed'",
                (now, now, parent),
            )
        return rows

    # -- writes -------------------------------------------------------------------------------
    def insert(
        self,
        *,
        job_id: str,
        owner: str,
        process_id: str,
        scene: str,
        scene_hash: str,
        engine_version: str,
        idempotency_key: str | None = None,
        request_hash: str | None = None,
        estimate: dict[str, Any] | None = None,
        status: str = "accepted",
        message: str = "queued",
        progress: float = 0.0,
        reused_from: str | None = None,
        outputs: list[str] | None = None,
        max_unfinished: int | None = None,
        parent: str | None = None,
        point: int | None = None,
        params: dict[str, Any] | None = None,
        client: str | None = None,
        overrides: list[Any] | None = None,
        children: Sequence[dict[str, Any]] = (),
    ) -> Job:
        """Add a job. Raises :class:`IdempotencyConflict` if the owner already used the key,
        and :class:`QueueFull` if ``max_unfinished`` is given and the owner (with ``client``:
        the owner's jobs from that client address) already has that many unfinished jobs
        (checked in the same transaction; the points of a sweep are not counted, their sweep
        is). ``children``: keyword dicts of further rows (a sweep's points) inserted in the
        same transaction."""
        row = {
            k: v
            for k, v in locals().items()
            if k not in ("self", "max_unfinished", "children", "row")
        }
        try:
            with self._tx() as db:
                if max_unfinished is not None and status in UNFINISHED:
                    n = db.execute(
                        "SELECT COUNT(*) FROM jobs WHERE owner = ? "
                        "AND status IN ('accepted', 'running') AND parent IS NULL"
                        + ("" if client is None else " AND client = ?"),
                        (owner,) if client is None else (owner, client),
                    ).fetchone()[0]
                    if n >= max_unfinished:
                        raise QueueFull(int(n))
                self._insert_row(db, row)
                for child in children:
                    self._insert_row(db, child)
        except sqlite3.IntegrityError:
            if idempotency_key is None:
                raise
            existing = self.by_idempotency_key(owner, idempotency_key)
            if existing is None:  # pragma: no cover - the clash was on something else
                raise
            raise IdempotencyConflict(existing) from None
        job = self.get(job_id)
        assert job is not None
        return job

    @staticmethod
    def _insert_row(db: sqlite3.Connection, r: dict[str, Any]) -> None:
        now = time.time()
        status = r.get("status", "accepted")
        finished = now if status in ("successful", "failed", "dismissed") else None
        started = now if finished is not None or status == "running" else None
        db.execute(
            "INSERT INTO jobs (id, owner, process_id, status, scene, scene_hash, "
            "engine_version, idempotency_key, request_hash, progress, message, created, "
            "started, finished, updated, reused_from, estimate, outputs, attempt, parent, "
            "point, params, client, overrides) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                r["job_id"],
                r["owner"],
                r["process_id"],
                status,
                r["scene"],
                r["scene_hash"],
                r["engine_version"],
                r.get("idempotency_key"),
                r.get("request_hash"),
                r.get("progress", 0.0),
                r.get("message", "queued"),
                now,
                started,
                finished,
                now,
                r.get("reused_from"),
                _dumps(r.get("estimate")),
                _dumps(r.get("outputs")),
                1 if status == "running" else 0,
                r.get("parent"),
                r.get("point"),
                _dumps(r.get("params")),
                r.get("client"),
                _dumps(r.get("overrides")),
            ),
        )

    def claim(self, n: int) -> list[Job]:
        """Take up to ``n`` queued jobs, oldest first: status running, attempt + 1."""
        if n <= 0:
            return []
        now = time.time()
        with self._tx() as db:
            ids = [
                r[0]
                for r in db.execute(
                    "SELECT id FROM jobs WHERE status = 'accepted' AND process_id = ? "
                    "ORDER BY created, point, id LIMIT ?",
                    (RUN_PROCESS, n),
                )
            ]
            for job_id in ids:
                db.execute(
                    "UPDATE jobs SET status = 'running', attempt = attempt + 1, started = ?, "
                    "updated = ?, progress = 0, message = 'starting' WHERE id = ?",
                    (now, now, job_id),
                )
        jobs = [self.get(i) for i in ids]
        return [j for j in jobs if j is not None]

    def report(self, job_id: str, attempt: int, progress: float, message: str) -> bool:
        """Progress of a running attempt; False when the attempt must stop (the job was
        dismissed, or another attempt owns it)."""
        cur = self._db().execute(
            "UPDATE jobs SET progress = ?, message = ?, updated = ? "
            "WHERE id = ? AND attempt = ? AND status = 'running'",
            (max(0.0, min(100.0, progress)), message, time.time(), job_id, attempt),
        )
        return cur.rowcount == 1

    def still_running(self, job_id: str, attempt: int) -> bool:
        """True while this attempt of the job should go on (the worker's cancel check)."""
        row = (
            self._db()
            .execute("SELECT status, attempt FROM jobs WHERE id = ?", (job_id,))
            .fetchone()
        )
        return row is not None and row[0] == "running" and int(row[1]) == attempt

    def finish(
        self,
        job_id: str,
        attempt: int,
        status: str,
        message: str,
        *,
        error: dict[str, Any] | None = None,
        outputs: list[str] | None = None,
    ) -> bool:
        """Record the outcome of a running attempt; False if the row had moved on (dismissed,
        re-claimed), in which case nothing is written."""
        if status not in ("successful", "failed", "dismissed", "accepted"):
            raise ValueError(f"cannot finish a job as {status!r}")
        now = time.time()
        progress_sql = "100" if status == "successful" else "progress"
        finished = None if status == "accepted" else now
        cur = self._db().execute(
            f"UPDATE jobs SET status = ?, message = ?, finished = ?, updated = ?, "
            f"progress = {progress_sql}, error = ?, outputs = COALESCE(?, outputs) "
            "WHERE id = ? AND attempt = ? AND status = 'running'",
            (status, message, finished, now, _dumps(error), _dumps(outputs), job_id, attempt),
        )
        return cur.rowcount == 1

    def requeue(self, job_id: str, message: str) -> bool:
        """Put a running job back in the queue (restart recovery)."""
        cur = self._db().execute(
            "UPDATE jobs SET status = 'accepted', progress = 0, message = ?, started = NULL, "
            "updated = ? WHERE id = ? AND status = 'running'",
            (message, time.time(), job_id),
        )
        return cur.rowcount == 1

    def fail(self, job_id: str, message: str, error: dict[str, Any] | None = None) -> bool:
        """Fail an unfinished job whatever its attempt (restart recovery)."""
        now = time.time()
        cur = self._db().execute(
            "UPDATE jobs SET status = 'failed', message = ?, error = ?, finished = ?, "
            "updated = ? WHERE id = ? AND status IN ('accepted', 'running')",
            (message, _dumps(error), now, now, job_id),
        )
        return cur.rowcount == 1

    def mark_successful(self, job_id: str, message: str, outputs: list[str]) -> bool:
        """A running job whose results were found complete on disk (restart recovery)."""
        now = time.time()
        cur = self._db().execute(
            "UPDATE jobs SET status = 'successful', message = ?, outputs = ?, progress = 100, "
            "finished = ?, updated = ? WHERE id = ? AND status = 'running'",
            (message, _dumps(outputs), now, now, job_id),
        )
        return cur.rowcount == 1

    def dismiss(self, job_id: str, owner: str | None = None) -> tuple[Job, str] | None:
        """Dismiss a job: ``(job after, status before)``, or None if there is no such job (of
        this owner). A queued job never starts; a running one is told to stop by its row
        (its next progress write or cancel check fails); a finished one is marked dismissed
        (the caller deletes its results). Dismissing twice changes nothing."""
        now = time.time()
        with self._tx() as db:
            row = db.execute("SELECT owner, status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None or (owner is not None and row["owner"] != owner):
                return None
            before = str(row["status"])
            if before != "dismissed":
                message = {
                    "accepted": "dismissed before it started",
                    "running": "dismissed while running; the run is being stopped",
                }.get(before, f"dismissed after it had finished ({before}); results deleted")
                db.execute(
                    "UPDATE jobs SET status = 'dismissed', message = ?, finished = ?, "
                    "updated = ? WHERE id = ?",
                    (message, now, now, job_id),
                )
        job = self.get(job_id)
        assert job is not None
        return job, before

    def mark_damaged(self, job_id: str, output: str, file: str, why: str) -> None:
        """Record that a stored output of the job was found damaged (kept until the job goes;
        a damaged job is never the source of a reused result)."""
        entry = json.dumps({"file": file, "why": why, "detected": time.time()})
        self._db().execute(
            "UPDATE jobs SET damage = json_set(COALESCE(damage, '{}'), '$.' || json_quote(?), "
            "json(?)), updated = ? WHERE id = ?",
            (output, entry, time.time(), job_id),
        )

    def set_message(self, job_id: str, message: str) -> None:
        self._db().execute(
            "UPDATE jobs SET message = ?, updated = ? WHERE id = ?",
            (message, time.time(), job_id),
        )

    # -- retention ----------------------------------------------------------------------------
    def finished_units(self) -> list[tuple[str, float]]:
        """``(id, finished)`` of every finished job that is not a sweep's point (a sweep stands
        for its points; a point whose sweep's row is gone stands for itself), oldest first; a
        unit with an unfinished member is left out."""
        rows = self._db().execute(
            "SELECT id, COALESCE(finished, updated) AS t FROM jobs AS j "
            "WHERE status IN ('successful', 'failed', 'dismissed') AND (parent IS NULL "
            "OR NOT EXISTS (SELECT 1 FROM jobs AS p WHERE p.id = j.parent)) "
            "AND NOT EXISTS (SELECT 1 FROM jobs AS c WHERE c.parent = j.id "
            "AND c.status IN ('accepted', 'running')) ORDER BY t, id"
        )
        return [(str(r[0]), float(r[1])) for r in rows]

    def unit_members(self, job_id: str) -> list[str]:
        """The job and, for a sweep, its points."""
        rows = self._db().execute(
            "SELECT id FROM jobs WHERE id = ? OR parent = ?", (job_id, job_id)
        )
        return [str(r[0]) for r in rows]

    def delete_unit(self, job_id: str) -> list[str]:
        """Delete a finished job (a sweep with its points) in one transaction; the ids deleted,
        none if a member is unfinished (queued or running) by now."""
        with self._tx() as db:
            found = db.execute("SELECT id FROM jobs WHERE id = ? OR parent = ?", (job_id, job_id))
            ids = [str(r[0]) for r in found]
            busy = db.execute(
                "SELECT COUNT(*) FROM jobs WHERE (id = ? OR parent = ?) "
                "AND status IN ('accepted', 'running')",
                (job_id, job_id),
            ).fetchone()[0]
            if busy:
                return []
            db.execute("DELETE FROM jobs WHERE id = ? OR parent = ?", (job_id, job_id))
        return ids

    def all_ids(self) -> set[str]:
        """Every job id in the table."""
        return {str(r[0]) for r in self._db().execute("SELECT id FROM jobs")}


class QueueFull(Exception):
    """The owner already has the most unfinished jobs allowed."""

    def __init__(self, count: int) -> None:
        super().__init__(count)
        self.count = count
