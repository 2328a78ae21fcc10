"""Where planning runs: worker threads that share themselves fairly between requests, and
admission control, so a burst gets a prompt 503 OVERLOADED instead of an unbounded queue.

Two pools of as many threads as there are cores: ``interactive`` for single plans (plan,
compare, map decoding) and ``bulk`` for the many small tasks of batch queries and
cost-matrix rows. Kernels release the GIL, so the threads plan in parallel, and a long bulk
request can take at most the bulk pool: single plans keep their own threads (the operating
system shares the cores between the two). Within a pool, tasks are taken from the requests
in turn (round robin), so one request's ten thousand rows do not delay another's.

A request holds its admission until its tasks finish, which the planning budget
(timeout_ms) bounds, even when the client has gone away: slots are never leaked.
"""
from __future__ import annotations

import asyncio
import itertools
import threading
from collections import OrderedDict, deque
from concurrent.futures import Future
from contextlib import asynccontextmanager
from typing import Any, Callable, Iterable, Sequence

from .errors import Overloaded


class FairPool:
    """Worker threads taking tasks from per-request queues in turn. The workers start with
    the first task and end at :meth:`close` (an app's lifespan may start again after it)."""

    def __init__(self, workers: int, name: str, thread_init: Callable[[], None] | None = None):
        self.workers, self.name, self.thread_init = workers, name, thread_init
        self._queues: OrderedDict[int, deque] = OrderedDict()
        self._cv = threading.Condition()
        self._tickets = itertools.count()
        #: the workers' generation (0: none running); a closed generation drains and ends
        self._generation, self._running = 0, False

    def _start(self) -> None:
        """Start a generation of workers unless one runs (the caller holds ``_cv``)."""
        if self._running:
            return
        self._running = True
        self._generation += 1
        for i in range(self.workers):
            threading.Thread(target=self._work, args=(self._generation,),
                             name=f"{self.name}-{i}", daemon=True).start()

    def close(self) -> None:
        """Let the workers finish the tasks queued and exit."""
        with self._cv:
            self._running = False
            self._cv.notify_all()

    def submit_all(self, fn: Callable[[Any], Any], items: Iterable) -> list[Future]:
        """One future per item, queued as one request's tasks."""
        futures = []
        with self._cv:
            self._start()
            q = self._queues.setdefault(next(self._tickets), deque())
            for item in items:
                f: Future = Future()
                q.append((fn, item, f))
                futures.append(f)
            self._cv.notify(len(futures))
        return futures

    def queued(self) -> int:
        """Tasks waiting for a thread."""
        with self._cv:
            return sum(len(q) for q in self._queues.values())

    def _next(self, generation: int):
        """The next task, in turn between requests; None once this worker's generation is
        closed and nothing is queued."""
        with self._cv:
            while not self._queues:
                if not self._running or self._generation != generation:
                    return None
                self._cv.wait()
            ticket, q = next(iter(self._queues.items()))
            task = q.popleft()
            del self._queues[ticket]
            if q:                       # the request goes to the back of the line
                self._queues[ticket] = q
            return task

    def _work(self, generation: int) -> None:
        if self.thread_init is not None:
            self.thread_init()
        while (task := self._next(generation)) is not None:
            fn, item, f = task
            if not f.set_running_or_notify_cancel():
                continue
            try:
                f.set_result(fn(item))
            except BaseException as e:       # handed to the waiting request
                f.set_exception(e)

    def map(self, fn: Callable[[Any], Any], items: Sequence) -> list:
        """``[fn(i) for i in items]`` on the pool, from a thread that is not one of its
        workers (blocking)."""
        return [f.result() for f in self.submit_all(fn, items)]

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` on the pool, awaited from the event loop."""
        (f,) = self.submit_all(lambda _: fn(*args), [None])
        return await asyncio.wrap_future(f)


class Scheduler:
    """The two pools, and an admission limit for each (requests in flight, queued
    included): ``concurrency + queue_limit``."""

    def __init__(self, concurrency: int, queue_limit: int,
                 thread_init: Callable[[], None] | None = None):
        self.concurrency = concurrency
        self.limit = concurrency + queue_limit
        self.interactive = FairPool(concurrency, "plan", thread_init)
        self.bulk = FairPool(concurrency, "bulk", thread_init)
        self.in_flight = {"interactive": 0, "bulk": 0}
        self._lock = threading.Lock()

    def close(self) -> None:
        self.interactive.close()
        self.bulk.close()

    def idle(self) -> bool:
        """No other request is in flight: small work may run inline, on the event loop.
        Under load it goes to the threads, so the loop stays free for I/O and /healthz."""
        return self.admitted <= 1

    @property
    def admitted(self) -> int:
        return sum(self.in_flight.values())

    @asynccontextmanager
    async def admit(self, kind: str = "interactive"):
        """Hold one admission of ``kind`` ("interactive": plans, compares, maps; "bulk":
        batches, cost matrices) for a request, or raise OVERLOADED when all are taken."""
        with self._lock:
            if self.in_flight[kind] >= self.limit:
                raise Overloaded("all planner slots are busy; retry shortly",
                                 {"in_flight": self.in_flight[kind], "limit": self.limit,
                                  "kind": kind})
            self.in_flight[kind] += 1
        try:
            yield
        finally:
            with self._lock:
                self.in_flight[kind] -= 1
