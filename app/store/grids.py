"""The parsed maps in memory, by content or bundled id: contents never change, so the cache
is never stale. It is bounded in bytes, counting each grid's search arrays (a grid reports
when it builds new ones), and new maps' search arrays are built on a thread of its own.

When maps leave the cache, the C allocator is asked to give the memory back to the system
(glibc's ``malloc_trim``, at most every TRIM_EVERY_S seconds, on the preparing thread):
without it the process keeps what the allocator holds, and its resident size grew with
every new map while the cache counted its budget (48 maps of 1024², 1357 MiB resident for
245 MiB cached)."""
from __future__ import annotations

import ctypes
import ctypes.util
import threading
import time
import weakref
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

from planner_core import Grid

#: the fewest seconds between two trims of the allocator
TRIM_EVERY_S = 2.0


def _malloc_trim():
    """glibc's ``malloc_trim``, or None where there is none."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


MALLOC_TRIM = _malloc_trim()


class GridCache:
    """``cache_bytes``: the budget; ``thread_init``: run first on the preparing thread."""

    def __init__(self, cache_bytes: int, thread_init: Callable[[], None] | None = None):
        self.cache_bytes, self.thread_init = cache_bytes, thread_init
        self._grids: OrderedDict[str, Grid] = OrderedDict()
        self._lock = threading.Lock()
        #: lookups served from memory, and those that had to load a map
        self.hits = self.misses = 0
        #: the thread that prepares maps, made when first needed, ended by close()
        self._preparer: ThreadPoolExecutor | None = None
        self._preparer_lock = threading.Lock()
        self._trimmed_at = 0.0

    def peek(self, mid: str) -> Grid | None:
        """The grid if it is in memory (no counting, no reordering)."""
        with self._lock:
            return self._grids.get(mid)

    def get(self, mid: str) -> Grid | None:
        """The grid if it is in memory, now the newest entry (counted as a hit or miss)."""
        with self._lock:
            g = self._grids.get(mid)
            if g is not None:
                self._grids.move_to_end(mid)
                self.hits += 1
            else:
                self.misses += 1
        return g

    def remember(self, mid: str, grid: Grid) -> None:
        """Keep ``grid`` as the newest entry and hold the cache to its byte budget (again
        whenever the grid builds new search arrays)."""
        with self._lock:
            self._grids[mid] = grid
            self._grids.move_to_end(mid)
        grid.on_growth = self._growth_signal(mid, grid)
        self.trim(mid, grid)

    def _growth_signal(self, mid: str, grid: Grid):
        """``trim`` for ``grid`` when it grows, through a weak reference (not a cycle: an
        evicted grid is freed at once, not at the garbage collector's next full pass)."""
        ref = weakref.ref(grid)

        def grown() -> None:
            g = ref()
            if g is not None:
                self.trim(mid, g)
        return grown

    def forget(self, mid: str) -> None:
        with self._lock:
            self._grids.pop(mid, None)

    def trim(self, mid: str, grid: Grid) -> None:
        """Trim the cache to its byte budget, counting each grid's search arrays: the
        oldest maps go first, and a map alone over the budget keeps only its newest
        search arrays."""
        with self._lock:
            if self._grids.get(mid) is not grid:
                return
            sizes = {k: g.nbytes for k, g in self._grids.items()}
            total = sum(sizes.values())
            evicted = False
            while total > self.cache_bytes and len(self._grids) > 1:
                old, _ = self._grids.popitem(last=False)
                total -= sizes[old]
                evicted = True
        if total > self.cache_bytes:
            grid.trim_search_grids(1)
            evicted = True
        if evicted:
            self._give_back()

    def _give_back(self) -> None:
        """Ask the allocator to return freed memory, soon and not too often."""
        now = time.monotonic()
        if MALLOC_TRIM is None or now - self._trimmed_at < TRIM_EVERY_S:
            return
        self._trimmed_at = now
        self._run(MALLOC_TRIM, 0)

    def prepare(self, mid: str, grid: Grid) -> None:
        """Build ``grid``'s search caches now, then hold the budget with them counted."""
        grid.prepare()
        self.trim(mid, grid)

    def prepare_later(self, mid: str, grid: Grid) -> None:
        """:meth:`prepare` off the request path (one thread: the kernels release the GIL,
        so requests go on meanwhile)."""
        self._run(self.prepare, mid, grid)

    def _run(self, fn, *args) -> None:
        """``fn(*args)`` on the preparing thread."""
        with self._preparer_lock:
            if self._preparer is None:
                self._preparer = ThreadPoolExecutor(1, thread_name_prefix="map-prepare",
                                                    initializer=self.thread_init)
            self._preparer.submit(fn, *args)

    def stats(self) -> dict[str, int]:
        with self._lock:
            return {"maps": len(self._grids),
                    "bytes": sum(g.nbytes for g in self._grids.values())}

    def close(self) -> None:
        """Stop preparing maps (one in progress finishes)."""
        with self._preparer_lock:
            preparer, self._preparer = self._preparer, None
        if preparer is not None:
            preparer.shutdown(wait=False, cancel_futures=True)
