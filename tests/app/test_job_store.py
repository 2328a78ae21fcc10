"""The job store on its own, with operations of its own: progress counted in rows,
cancelling between rows, the bound on jobs, expiry, and failures kept as errors."""
import time
from contextlib import contextmanager
from types import SimpleNamespace

import pytest
from pydantic import BaseModel

from app.budgets import TimeBudget
from app.errors import Overloaded
from app.jobs import JobStore
from app.operations import Operation
from app.operations.runner import Executor
from app.settings import Settings
from planner_core.errors import InvalidRequest
from planner_core.search.workspace import WorkspacePool


class Rows(BaseModel):
    n: int
    map_id: str | None = None


class Answer(BaseModel):
    total: int


class Store:
    """A map store's pinning, recorded."""

    def __init__(self):
        self.pins = []

    @contextmanager
    def pinned(self, ref, ttl_s):
        self.pins.append(ref)
        yield None if ref is None else ref + "@1"


def rows_handler(req: Rows, ctx) -> Answer:
    return Answer(total=sum(ctx.map_rows(lambda k: (time.sleep(0.01), k)[1], list(range(req.n)))))


def fail(req: Rows, ctx):
    raise RuntimeError("boom")


KINDS = {"rows": Operation("rows", rows_handler, runs="orchestrate", request=Rows),
         "one": Operation("one", lambda req, ctx: Answer(total=req.n), request=Rows),
         "fail": Operation("fail", fail, request=Rows)}


def job_store(max_jobs=8, ttl_s=60.0):
    store = Store()

    def serial(fn, items):
        return [fn(i) for i in items]

    def context():
        return SimpleNamespace(app=SimpleNamespace(settings=Settings(), store=store),
                               map_rows=serial, time=TimeBudget(1000.0))
    return JobStore(KINDS, Executor(WorkspacePool(1 << 20)), context, max_jobs, ttl_s,
                    workers=2), store


def wait(jobs, job_id, status):
    deadline = time.monotonic() + 10
    while jobs.get(job_id).status != status:
        assert time.monotonic() < deadline, jobs.get(job_id).info()
        time.sleep(0.005)
    return jobs.get(job_id)


def test_a_job_runs_its_operation_and_counts_rows():
    jobs, store = job_store()
    job = wait(jobs, jobs.submit("rows", {"n": 20, "map_id": "bay"}).id, "done")
    assert job.result == b'{"total":190}'
    assert job.info()["progress"] == {"done": 20, "total": 20}
    assert store.pins == ["bay"] and job.request.map_id == "bay@1"  # ran on the pinned version
    one = wait(jobs, jobs.submit("one", {"n": 3}).id, "done")
    assert one.result == b'{"total":3}' and one.info()["progress"] == {"done": 1, "total": 1}
    jobs.close()


def test_a_cancelled_job_stops_between_rows_and_keeps_no_result():
    jobs, _ = job_store()
    job = jobs.submit("rows", {"n": 500})
    wait(jobs, job.id, "running")
    time.sleep(0.05)
    jobs.cancel(job.id)
    time.sleep(0.1)
    info = jobs.get(job.id).info()
    assert info["status"] == "cancelled" and jobs.get(job.id).result is None
    assert info["progress"]["done"] < 500
    jobs.cancel(job.id)                                  # a finished job is removed
    with pytest.raises(Exception) as e:
        jobs.get(job.id)
    assert e.value.code == "NOT_FOUND"
    jobs.close()


def test_the_store_is_bounded_and_finished_jobs_expire():
    jobs, _ = job_store(max_jobs=2, ttl_s=0.05)
    a, b = jobs.submit("one", {"n": 1}), jobs.submit("one", {"n": 2})
    with pytest.raises(Overloaded):
        jobs.submit("one", {"n": 3})
    wait(jobs, a.id, "done")
    wait(jobs, b.id, "done")
    time.sleep(0.1)                                      # both past their TTL
    assert jobs.submit("one", {"n": 4}).status in ("queued", "running", "done")
    jobs.close()


def test_bad_requests_are_refused_and_failures_are_kept():
    jobs, _ = job_store()
    with pytest.raises(InvalidRequest):
        jobs.submit("rows", {"n": "many"})
    job = wait(jobs, jobs.submit("fail", {"n": 1}).id, "failed")
    assert job.error["code"] == "INTERNAL" and job.error["details"] == {"type": "RuntimeError"}
    jobs.close()
