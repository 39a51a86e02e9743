"""A bounded load test against a real ``tsunami2d serve`` (issue 25, "Checks that stay"): 100
concurrent submits and 200 concurrent status reads, then every job dismissed at once.

It checks the answers, not their timings: no 5xx and no dropped connection in any phase,
every submit answered 201 (with its Location) or, past the per-client queue quota, the
documented 429 problem with Retry-After, the quota held exactly under the concurrent submits
(no race admits one job too many), every status read the job's statusInfo, every dismissal
done, and the service healthy after. The p50/p95 latencies are printed; they are measured by
``benchmarks/service_load.py`` (the same burst, :func:`service_load.burst`) and reported in
docs/service.md. The jobs are held (the worker is stopped under a blocker job), so nothing
is computed: about 10-15 s in all.
"""

from __future__ import annotations

import pathlib
import sys

import httpx
import pytest
from svc_helpers import ROOT, Server

sys.path.insert(0, str(ROOT / "benchmarks"))
import service_load  # noqa: E402  (benchmarks/ is not a package)

SUBMITS = 100
READS = 200
#: The per-client queue quota: the blocker job and 59 of the burst; the other 41 get 429.
QUOTA = 60

pytestmark = pytest.mark.slow


def test_100_concurrent_submits_and_200_status_reads(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    srv = Server(tmp_path / "data", TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT=str(QUOTA)).start()
    try:
        with service_load.held(srv.url):
            submit, read, dismiss = service_load.burst(srv.url, SUBMITS, READS, "seed")
        with capsys.disabled():
            print()
            for phase in (submit, read, dismiss):
                print("  " + phase.line())

        for phase in (submit, read, dismiss):
            bad = [c for c in phase.codes if not isinstance(c, int) or c >= 500]
            assert not bad, f"{phase.name}: {phase.line()}"
        assert len(submit.codes) == SUBMITS and len(read.codes) == READS

        admitted = [i for i, c in enumerate(submit.codes) if c == 201]
        refused = [i for i, c in enumerate(submit.codes) if c == 429]
        assert len(admitted) + len(refused) == SUBMITS, submit.line()
        assert len(admitted) == QUOTA - 1, submit.line()  # the blocker holds one place
        ids = {submit.bodies[i]["jobID"] for i in admitted}
        assert len(ids) == len(admitted)
        for i in admitted:
            doc, headers = submit.bodies[i], submit.headers[i]
            assert doc["status"] == "accepted"
            assert headers["location"] == f"{srv.url}/jobs/{doc['jobID']}"
        for i in refused:
            doc, headers = submit.bodies[i], submit.headers[i]
            assert headers["content-type"] == "application/problem+json"
            assert int(headers["retry-after"]) > 0
            assert doc["status"] == 429 and doc["type"].endswith("/too-many-jobs"), doc
            assert f"allows {QUOTA} per client" in doc["detail"], doc

        assert set(read.codes) == {200}
        assert {doc["jobID"] for doc in read.bodies} == ids
        assert {doc["status"] for doc in read.bodies} == {"accepted"}  # held: none ran
        assert set(dismiss.codes) == {200}
        assert {doc["status"] for doc in dismiss.bodies} == {"dismissed"}

        health = httpx.get(f"{srv.url}/health", timeout=10)
        assert health.status_code == 200
        jobs = health.json()["jobs"]
        assert jobs["dismissed"] == QUOTA and jobs["accepted"] == jobs["running"] == 0, jobs
        assert jobs["successful"] == jobs["failed"] == 0
    finally:
        srv.stop()
