"""Where planning runs: worker threads behind a capacity limiter sized to the cores, and
admission control so a burst gets a prompt 503 OVERLOADED instead of an unbounded queue.

Kernels release the GIL, so the threads plan in parallel. A request holds its slot until
its thread finishes, which the planning budget (timeout_ms) bounds, even when the client
has gone away: slots are never leaked and never over-committed.
"""
from __future__ import annotations

import threading
from contextlib import asynccontextmanager
from typing import Any, Callable

import anyio
import anyio.to_thread

from .errors import ApiError


class PlannerPool:
    def __init__(self, concurrency: int, queue_limit: int):
        self.concurrency = concurrency
        self.limit = concurrency + queue_limit
        self.limiter = anyio.CapacityLimiter(concurrency)
        self.admitted = 0
        self._lock = threading.Lock()

    @asynccontextmanager
    async def admit(self):
        """Hold one admission for a request, or raise OVERLOADED when the queue is full."""
        with self._lock:
            if self.admitted >= self.limit:
                raise ApiError("OVERLOADED", "all planner slots are busy; retry shortly",
                               {"in_flight": self.admitted, "limit": self.limit},
                               headers={"Retry-After": "1"})
            self.admitted += 1
        try:
            yield
        finally:
            with self._lock:
                self.admitted -= 1

    async def run(self, fn: Callable[..., Any], *args: Any, inline: bool = False) -> Any:
        """Run ``fn(*args)`` on a planner thread, or right here when ``inline`` (for work
        known to take well under a millisecond or two)."""
        if inline:
            return fn(*args)
        return await anyio.to_thread.run_sync(fn, *args, limiter=self.limiter)

    async def map(self, fn: Callable[[Any], Any], items: list) -> list:
        """``[fn(i) for i in items]``, split into one chunk per planner thread."""
        n = max(1, min(self.concurrency, len(items)))
        chunks = [items[i::n] for i in range(n)]
        out: list[list] = [[] for _ in range(n)]

        async def work(k: int) -> None:
            out[k] = await self.run(lambda: [fn(i) for i in chunks[k]])

        async with anyio.create_task_group() as tg:
            for k in range(n):
                tg.start_soon(work, k)
        merged: list = [None] * len(items)
        for k in range(n):
            merged[k::n] = out[k]
        return merged
