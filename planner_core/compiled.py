"""Which groups of compiled kernels are warm in this process, so that compiling is never
timed against a budget.

numba compiles a kernel (or loads it from its on-disk cache) the first time it is called
with given argument types: seconds when cold, up to a second from the cache. A budget
(``timeout_ms``, ``time_limit_ms``) that started before that would be spent on compiling,
and a first plan would answer TIMEOUT. So the kernels are warmed in groups, each group as a
whole and once per process, *before* the work that needs it starts its clock: ``plan()``
calls :func:`ensure` with its algorithm's successor kind, ``plan_fleet`` with ``"fleet"``.

The groups (:data:`GROUPS`) are the catalogue's successor kinds (``grid``, ``jump``,
``jump_table``, ``any_angle``, ``two_sided``) and ``fleet``; what warms each one is
registered by :mod:`planner_core.warm`, which also has ``warm()`` for all of them.
"""
from __future__ import annotations

import logging
import sys
import threading
import time
from typing import Callable

log = logging.getLogger("planner")

#: every group, commonest first (the default algorithm's ``grid`` kernels lead)
GROUPS = ("grid", "jump", "any_angle", "two_sided", "jump_table", "fleet")

_warmers: dict[str, Callable[[], None]] = {}
_locks = {g: threading.RLock() for g in GROUPS}
_seconds: dict[str, float] = {}
#: per group, the kernels this process compiled itself (not loaded from numba's cache)
_compiled: dict[str, int] = {}
_inside = threading.local()


def register(group: str, warmer: Callable[[], None]) -> None:
    """``warmer()`` compiles every kernel of ``group`` (a name of :data:`GROUPS`)."""
    if group not in _locks:
        raise ValueError(f"unknown kernel group {group!r}")
    _warmers[group] = warmer


def ready(group: str) -> bool:
    """True once ``group``'s kernels are compiled in this process."""
    return group in _seconds


def status() -> dict[str, float | None]:
    """Each group's warm-up time in seconds, or None while it is not warm."""
    return {g: _seconds.get(g) for g in GROUPS}


def compiled_here() -> dict[str, int]:
    """Per warm group, the kernels this process compiled rather than loaded from numba's
    on-disk cache (0 when a warm-up in another process filled the cache)."""
    return dict(_compiled)


def _cache_misses() -> int:
    """Compilations of this package's kernels in this process: each is a cache miss."""
    from numba.core.registry import CPUDispatcher
    seen: dict[int, CPUDispatcher] = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("planner_core") and module is not None:
            for value in list(vars(module).values()):
                if isinstance(value, CPUDispatcher):
                    seen[id(value)] = value
    return sum(sum(d.stats.cache_misses.values()) for d in seen.values())


def ensure(group: str) -> float:
    """Compile ``group``'s kernels unless they are warm (waiting for another thread that
    is compiling them); returns the seconds this call spent. A warmer's own plans, which
    call this again, return at once."""
    if group in _seconds or getattr(_inside, "depth", 0):
        return 0.0
    t0 = time.perf_counter()
    with _locks[group]:
        if group in _seconds:
            return time.perf_counter() - t0
        warmer = _warmers.get(group)
        misses = _cache_misses()
        _inside.depth = getattr(_inside, "depth", 0) + 1
        try:
            if warmer is not None:
                warmer()
        except Exception:        # the kernels then compile on first use, in the budget
            log.exception("warming the %s kernels failed", group)
        finally:
            _inside.depth -= 1
        _compiled[group] = _cache_misses() - misses
        _seconds[group] = time.perf_counter() - t0
        log.info("%s kernels warm in %.1f s", group, _seconds[group])
    return time.perf_counter() - t0
