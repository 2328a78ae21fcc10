"""Asynchronous jobs: large work (a batch, a cost matrix, a fleet plan or assignment, a
slow plan) accepted at once and answered later.

A job's request is checked when it is posted (bad input is refused then, as the endpoint
would refuse it); it then runs on the service's job threads, its rows on the bulk planner
threads, and its status, progress and result are kept in this replica's memory: at most
``max_jobs`` jobs, finished ones for ``job_ttl_s`` seconds. Cancelling spends the job's
budget (:func:`planner_core.clock.stopped_by`): its work, rows and solvers alike, stops at
its next deadline check, and any result is discarded.
"""
from __future__ import annotations

import itertools
import secrets
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Callable

import orjson
from fastapi.responses import Response
from pydantic import BaseModel, ValidationError

from planner_core.clock import stopped_by
from planner_core.errors import InvalidRequest, PlanningError

from .errors import ApiError, NotFound, error_of, validation_details
from .operations.base import Context, Operation
from .shares import check_room

#: runs an operation for a job, as a route's would run (:class:`app.operations.runner.Executor`)
Execute = Callable[[Operation, BaseModel, Context], Response]


class Cancelled(Exception):
    """The job was cancelled while it ran."""


@dataclass
class Job:
    id: str
    kind: str
    request: BaseModel
    created_at: float = field(default_factory=time.time)
    status: str = "queued"
    done: int = 0
    total: int = 0
    started_at: float | None = None
    finished_at: float | None = None
    result: bytes | None = None
    error: dict | None = None
    #: the caller that started it (:mod:`app.access`; None without API keys)
    owner: str | None = None
    cancel: threading.Event = field(default_factory=threading.Event)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def info(self) -> dict[str, Any]:
        """The job's status fields (``JobInfo`` without the result)."""
        out: dict[str, Any] = {"job_id": self.id, "kind": self.kind, "status": self.status,
                               "progress": {"done": self.done, "total": self.total},
                               "created_at": self.created_at}
        if self.started_at is not None:
            out["started_at"] = self.started_at
        if self.finished_at is not None:
            out["finished_at"] = self.finished_at
        if self.error is not None:
            out["error"] = self.error
        return out

    def info_json(self) -> bytes:
        """The whole ``JobInfo`` as JSON, its result spliced in as the bytes it was stored
        as (a result of megabytes is never parsed again)."""
        head, result = orjson.dumps(self.info()), self.result
        return head if result is None else head[:-1] + b',"result":' + result + b"}"

    def tracked(self, map_items: Callable) -> Callable:
        """A row mapper that counts the rows done and stops once the job is cancelled."""
        def run(fn, items):
            items = list(items)
            with self.lock:
                self.total += len(items)

            def one(item):
                if self.cancel.is_set():
                    raise Cancelled()
                with stopped_by(self.cancel):
                    out = fn(item)
                with self.lock:
                    self.done += 1
                return out
            return map_items(one, items)
        return run


class JobStore:
    """The jobs of one app. ``kinds``: the operations a job may run, run by ``execute``;
    ``context()``: the context they run with (its ``map_rows`` the bulk threads'; its
    map store pins a named map's version while a job runs); ``thread_init``: run first
    on each job thread."""

    def __init__(self, kinds: dict[str, Operation], execute: Execute,
                 context: Callable[[], Context], max_jobs: int, ttl_s: float, workers: int,
                 thread_init: Callable[[], None] | None = None, share: float = 1.0):
        self.kinds, self.execute, self.context = kinds, execute, context
        self.thread_init = thread_init
        #: ``share``: of ``max_jobs``, what one API key may hold (:mod:`.shares`)
        self.max_jobs, self.ttl_s, self.share = max_jobs, ttl_s, share
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self.workers = workers
        #: the job threads, made with the first job and shut down by :meth:`close`
        self._pool: ThreadPoolExecutor | None = None
        self._seq = itertools.count(1)

    def close(self) -> None:
        """Cancel every job not finished (a batch stops between rows) and shut the job
        threads down."""
        with self._lock:
            jobs = list(self._jobs.values())
            pool, self._pool = self._pool, None
        for job in jobs:
            job.cancel.set()
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)

    def submit(self, kind: str, request: dict, owner: str | None = None) -> Job:
        ctx = self.context()
        try:
            req = self.kinds[kind].request.model_validate(
                request, context={"settings": ctx.app.settings})
        except ValidationError as e:
            raise InvalidRequest("the job's request does not match its kind's schema",
                                 validation_details(e.errors())) from None
        with self._lock:
            self._prune()
            check_room(len(self._jobs), self.max_jobs,
                       sum(j.owner == owner for j in self._jobs.values()), self.share, owner,
                       "jobs (running, queued, and finished ones until their TTL)",
                       "max_jobs", retry_after=5)
            job = Job(f"j{next(self._seq)}-{secrets.token_hex(6)}", kind, req, owner=owner)
            self._jobs[job.id] = job
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="job",
                                                initializer=self.thread_init)
            self._pool.submit(self._run, job)
        return job

    def get(self, job_id: str, caller: str | None = None) -> Job:
        """The job, for its owner (another caller's job is not found)."""
        with self._lock:
            self._prune()
            job = self._jobs.get(job_id)
        if job is None or job.owner != caller:
            raise NotFound(f"no job {job_id[:80]!r} (jobs live in one replica's memory and "
                           f"are kept {self.ttl_s:g} s after they finish)", {"job_id": job_id[:80]})
        return job

    def cancel(self, job_id: str, caller: str | None = None) -> Job:
        """Cancel a queued or running job (it stays, ``cancelled``, until its TTL or a
        second DELETE); a finished one (done, failed or cancelled) is removed at once,
        freeing its slot."""
        job = self.get(job_id, caller)
        with job.lock:
            if job.finished_at is None:
                job.cancel.set()
                job.status = "cancelled"
                job.finished_at = time.time()
                return job
        with self._lock:
            self._jobs.pop(job_id, None)
        return job

    def _prune(self) -> None:
        now = time.time()
        for jid in [j.id for j in self._jobs.values()
                    if j.finished_at is not None and now - j.finished_at > self.ttl_s]:
            del self._jobs[jid]

    def _run(self, job: Job) -> None:
        with job.lock:
            if job.cancel.is_set():
                return
            job.status, job.started_at = "running", time.time()
        try:
            ctx = self.context()
            ref = getattr(job.request, "map_id", None)
            with ctx.app.store.pinned(ref, ctx.app.settings.max_timeout_ms / 1000 + 60) \
                    as used:
                if used is not None and used != ref:
                    job.request = job.request.model_copy(update={"map_id": used})
                body = self._execute(job, ctx)
            status, result, error = "done", body, None
        except Cancelled:
            status, result, error = "cancelled", None, None
        except (PlanningError, ApiError) as e:
            status, result, error = "failed", None, error_of(e)["error"]
        except Exception as e:                      # never lose a job silently
            status, result, error = "failed", None, {
                "code": "INTERNAL", "message": "internal error",
                "details": {"type": type(e).__name__}}
        with job.lock:
            if job.cancel.is_set():
                job.status, job.result = "cancelled", None
                return
            job.status, job.result, job.error = status, result, error
            job.finished_at = time.time()

    def _execute(self, job: Job, ctx: Context) -> bytes:
        """The job's operation, its rows counted (one task counts as one row)."""
        op = self.kinds[job.kind]
        ctx.map_rows = job.tracked(ctx.map_rows)
        if not op.rows:
            job.total = 1
        with stopped_by(job.cancel):
            body = self.execute(op, job.request, ctx).body
        if not op.rows:
            job.done = 1
        return bytes(body)
