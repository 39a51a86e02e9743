"""Retention: finished jobs' rows and result directories are deleted after a maximum age, and
the oldest first while the result files exceed a disk quota.

* A unit is a job of its own, or a sweep with all its points (a point never goes before its
  sweep, whose table links to it). Only finished units go (successful, failed, dismissed, every
  point included): never a queued or running job, and the delete re-checks that inside its
  transaction.
* Never a result being served: the results routes hold a :class:`Leases` lease on the job from
  before they read its row until the last byte of the response is sent, and the reuse of an
  identical result holds one on its source while it links the files. A unit with a lease is
  skipped (until the next pass); a job being deleted cannot be leased (its routes answer 404).
* The rows go first (one transaction), the files after, so that no route finds a row whose
  files are gone. Directories without a row (left by a crash between the two) go too, once an
  hour old: a reused result's directory exists a moment before its row does.
* The quota counts the files under ``data_dir/jobs`` by size, a hard-linked file (a reused
  result) once; deleting a unit frees only the files no other job links.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .jobs.store import JobStore
from .outputs import remove_results
from .problems import no_such_job
from .settings import Settings

log = logging.getLogger(__name__)

#: Age (s) after which a directory without a row is taken for debris.
ORPHAN_AGE = 3600.0


class Leases:
    """Which jobs' results are being read (served, linked), and which are being deleted.

    Thread-safe: the routes run in a thread pool, retention in the scheduler's thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._held: Counter[str] = Counter()
        self._deleting: set[str] = set()

    def acquire(self, job_id: str) -> bool:
        """Lease ``job_id``'s results; False if the job is being deleted."""
        with self._lock:
            if job_id in self._deleting:
                return False
            self._held[job_id] += 1
            return True

    def release(self, job_id: str) -> None:
        with self._lock:
            self._held[job_id] -= 1
            if self._held[job_id] <= 0:
                del self._held[job_id]

    @contextmanager
    def holding(self, job_id: str) -> Iterator[None]:
        """A lease for the block; 404 ``no-such-job`` if the job is being deleted."""
        if not self.acquire(job_id):
            raise no_such_job(job_id)
        try:
            yield
        finally:
            self.release(job_id)

    def held(self) -> dict[str, int]:
        """Job id -> number of leases held now."""
        with self._lock:
            return dict(self._held)

    def begin_delete(self, job_ids: list[str]) -> bool:
        """Mark jobs as being deleted unless one of them is leased; True if marked."""
        with self._lock:
            if any(self._held.get(j) for j in job_ids):
                return False
            self._deleting.update(job_ids)
            return True

    def end_delete(self, job_ids: list[str]) -> None:
        with self._lock:
            self._deleting.difference_update(job_ids)


@dataclass
class Report:
    """What one retention pass did."""

    at: float = 0.0
    removed_jobs: int = 0  # rows deleted (a sweep's points included)
    removed_by_age: int = 0  # units (jobs, sweeps with their points)
    removed_by_quota: int = 0
    skipped_leased: int = 0  # units left because a result was being read
    orphans: int = 0  # directories without a row removed
    usage_bytes: int = 0  # result files after the pass
    freed_bytes: int = 0
    seconds: float = 0.0
    removed: list[str] = field(default_factory=list, repr=False)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready copy (without the ids removed)."""
        return {k: v for k, v in self.__dict__.items() if k != "removed"}


class _Usage:
    """Bytes of the files under the jobs directory, by job, each inode counted once."""

    def __init__(self, jobs_dir: Path) -> None:
        self.files: dict[str, list[tuple[tuple[int, int], int]]] = {}
        self.links: Counter[tuple[int, int]] = Counter()  # links not yet deleted
        self.total = 0
        seen: set[tuple[int, int]] = set()
        try:
            entries = list(os.scandir(jobs_dir))
        except FileNotFoundError:
            entries = []
        for entry in entries:
            if not entry.is_dir(follow_symlinks=False):
                continue
            mine = self.files.setdefault(entry.name, [])
            for root, _dirs, names in os.walk(entry.path):
                for name in names:
                    try:
                        st = os.lstat(os.path.join(root, name))
                    except OSError:  # removed meanwhile
                        continue
                    inode = (st.st_dev, st.st_ino)
                    mine.append((inode, st.st_size))
                    if inode not in seen:
                        seen.add(inode)
                        self.links[inode] = st.st_nlink
                        self.total += st.st_size

    def free(self, job_id: str) -> int:
        """Book the deletion of one job's directory; the bytes it frees."""
        freed = 0
        for inode, size in self.files.pop(job_id, []):
            self.links[inode] -= 1
            if self.links[inode] == 0:  # its last link: the space comes back
                freed += size
        self.total -= freed
        return freed

    def would_free(self, job_ids: list[str]) -> int:
        """The bytes deleting these jobs' directories would free, booking nothing."""
        gone: Counter[tuple[int, int]] = Counter()
        sizes: dict[tuple[int, int], int] = {}
        for j in job_ids:
            for inode, size in self.files.get(j, []):
                gone[inode] += 1
                sizes[inode] = size
        return sum(sizes[i] for i, n in gone.items() if self.links[i] - n <= 0)


def apply_retention(
    store: JobStore, settings: Settings, leases: Leases, now: float | None = None
) -> Report:
    """One retention pass over the job table and ``settings.jobs_dir``: delete the finished
    units older than ``retention_max_age`` seconds (0: none by age), then, while the files
    exceed ``retention_max_bytes`` (0: no quota), the oldest finished units left. Leased units
    are skipped. Returns what was done."""
    t0 = time.monotonic()
    now = time.time() if now is None else now
    report = Report(at=now)
    usage = _Usage(settings.jobs_dir)
    units = store.finished_units()  # (id, finished), oldest first
    max_age, quota = settings.retention_max_age, settings.retention_max_bytes

    def remove(unit: str) -> bool:
        members = store.unit_members(unit)
        if not leases.begin_delete(members):
            report.skipped_leased += 1
            return False
        try:
            deleted = store.delete_unit(unit)
            for job_id in deleted:
                remove_results(settings.jobs_dir / job_id)
                report.freed_bytes += usage.free(job_id)
            report.removed_jobs += len(deleted)
            report.removed.extend(deleted)
            return bool(deleted)
        finally:
            leases.end_delete(members)

    left = []
    for unit, finished in units:
        if max_age > 0 and finished < now - max_age:
            if remove(unit):
                report.removed_by_age += 1
                continue
        left.append(unit)
    if quota > 0:
        for unit in left:
            if usage.total <= quota:
                break
            if usage.would_free(store.unit_members(unit)) == 0:
                continue  # its files are linked by younger jobs: deleting it frees nothing
            if remove(unit):
                report.removed_by_quota += 1
        if usage.total > quota:
            log.warning(
                "results take %d bytes, over the quota of %d (TSUNAMI2D_RETENTION_MAX_BYTES), "
                "with no finished job left to delete",
                usage.total,
                quota,
            )
    report.orphans = _remove_orphans(store, settings.jobs_dir, usage, now)
    report.usage_bytes = usage.total
    report.seconds = time.monotonic() - t0
    if report.removed_jobs or report.orphans:
        log.info("retention: %s", report.as_dict())
    return report


def _remove_orphans(store: JobStore, jobs_dir: Path, usage: _Usage, now: float) -> int:
    """Directories of jobs_dir without a row, an hour old or more (see the module docstring);
    their number."""
    known = store.all_ids()
    n = 0
    for name in list(usage.files):
        if name in known:
            continue
        path = jobs_dir / name
        try:
            if now - path.stat().st_mtime < ORPHAN_AGE:
                continue
        except OSError:
            continue
        if store.get(name) is None:  # not inserted since the ids were read
            remove_results(path)
            usage.free(name)
            n += 1
    return n
