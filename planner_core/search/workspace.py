"""Reusable search state, so a query allocates and clears nothing.

A workspace holds, for a grid of ``n`` padded cells, ``g`` (float64), ``mark`` (uint32) and
``parent`` (int32, a flat index) — 16 bytes a cell — plus the open-list arrays, which grow
with the frontier: the binary heap and its tie stack, and the radix-heap pool (allocated on
first use). A cell's state is read from ``mark`` against the search's generation ``gen``:
``mark == gen`` open, ``mark == gen + 1`` closed, anything else unseen; each search takes a
new pair of generations, so nothing is cleared between searches. Workspaces are handed out
to one search at a time from a bounded pool: state never lives on the grid, and concurrent
searches never share one.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

from .heap import grow, new_heap
from .radix import grow_pool, new_pool

POOL_BYTES = 1 << 30   # keep at most this much idle workspace memory
_GEN_LIMIT = np.iinfo(np.uint32).max - 2


class Workspace:
    __slots__ = ("n", "g", "mark", "parent", "heap", "stack", "gen", "pooled_bytes", "_radix",
                 "_nbytes")

    def __init__(self, n: int):
        self.n = n
        self.g = np.empty(n, np.float64)
        self.mark = np.zeros(n, np.uint32)
        self.parent = np.empty(n, np.int32)
        self.heap = new_heap(self.open_capacity)
        self.stack = np.empty(1024, np.int64)
        self.gen = 1
        self.pooled_bytes = 0
        self._radix = None
        self._count()

    @property
    def radix(self) -> tuple:
        """The radix-heap pool (``radix.new_pool``), allocated on first use."""
        if self._radix is None:
            self._radix = new_pool(self.open_capacity)
            self._count()
        return self._radix

    @property
    def open_capacity(self) -> int:
        """The open lists' first size: 1/64 of the cells (at least 4096), so a search on a
        large map seldom starts again for want of room."""
        return max(4096, self.n >> 6)

    @property
    def nbytes(self) -> int:
        """Bytes held (kept up to date by the methods that allocate)."""
        return self._nbytes

    def _count(self) -> None:
        self._nbytes = (self.g.nbytes + self.mark.nbytes + self.parent.nbytes
                        + self.stack.nbytes + sum(a.nbytes for a in self.heap)
                        + (0 if self._radix is None else sum(a.nbytes for a in self._radix)))

    def grow_heap(self) -> None:
        self.heap = grow(*self.heap)
        self._count()

    def grow_stack(self) -> None:
        self.stack = np.concatenate([self.stack, np.empty_like(self.stack)])
        self._count()

    def grow_radix(self) -> None:
        self._radix = grow_pool(*self.radix)
        self._count()

    def next_generation(self) -> int:
        """A fresh generation for one search (``gen`` open, ``gen + 1`` closed)."""
        self.gen += 2
        if self.gen >= _GEN_LIMIT:
            self.mark[:] = 0
            self.gen = 1
        return self.gen

    def expanded_mask(self) -> np.ndarray:
        """Bool mask (padded, flat) of the cells the last search expanded (closed)."""
        return self.mark == self.gen + 1


class WorkspacePool:
    """Idle workspaces by size, holding at most ``limit`` bytes in all."""

    def __init__(self, limit: int = POOL_BYTES):
        self.limit = limit
        self.idle: dict[int, list[Workspace]] = {}
        self.held = 0
        self.lock = threading.Lock()

    def take(self, n: int) -> "_Lease":
        """A workspace for ``n`` cells, for one ``with`` block; returned to the pool
        afterwards if there is room."""
        return _Lease(self, n)

    def reserve(self, n: int) -> None:
        """Make sure a workspace for ``n`` cells is idle here, its memory touched (so the
        first search on a new map does not pay for allocating and faulting it in)."""
        with self.lock:
            if self.idle.get(n):
                return
        with self.take(n) as ws:
            ws.g.fill(0.0)
            ws.parent.fill(0)
            ws.mark.fill(0)
            ws.radix[0].fill(0)

    def clear(self) -> None:
        with self.lock:
            self.idle.clear()
            self.held = 0


class _Lease:
    """The context manager of :meth:`WorkspacePool.take` (a class: a generator-based one costs
    more than a small search)."""
    __slots__ = ("pool", "n", "ws")

    def __init__(self, pool: WorkspacePool, n: int):
        self.pool, self.n = pool, n

    def __enter__(self) -> Workspace:
        pool = self.pool
        with pool.lock:
            free = pool.idle.get(self.n)
            ws = free.pop() if free else None
            if ws is not None:
                pool.held -= ws.pooled_bytes
        self.ws = ws = ws or Workspace(self.n)
        return ws

    def __exit__(self, *exc) -> None:
        pool, ws = self.pool, self.ws
        size = ws.nbytes
        with pool.lock:
            if pool.held + size <= pool.limit:
                ws.pooled_bytes = size
                pool.idle.setdefault(ws.n, []).append(ws)
                pool.held += size


#: the library's pool, used unless a caller binds its own (:func:`using`)
POOL = WorkspacePool()
_CURRENT: ContextVar[WorkspacePool] = ContextVar("workspace_pool")


def pool() -> WorkspacePool:
    """The pool searches take their workspaces from here: the one bound by :func:`using`
    (or :func:`bind`), else :data:`POOL`."""
    return _CURRENT.get(POOL)


def bind(p: WorkspacePool) -> None:
    """Bind ``p`` for the rest of this thread's context (a thread pool's initializer)."""
    _CURRENT.set(p)


@contextmanager
def using(p: WorkspacePool):
    """Bind ``p`` for a block (a service binds its own pool around its work)."""
    token = _CURRENT.set(p)
    try:
        yield p
    finally:
        _CURRENT.reset(token)
