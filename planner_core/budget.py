"""Planning budgets: ``timeout_ms`` and ``max_expansions`` as the kernels take them, and the
error a spent budget raises. The one place these are turned into each other."""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from .clock import clock
from .errors import Timeout
from .search.moves import EXPANSION_LIMIT

#: ``max_expansions`` when there is none
NO_LIMIT = int(np.iinfo(np.int64).max)


def deadline(timeout_ms: float | None, start: float | None = None) -> float:
    """The ``time.perf_counter()`` value at which ``timeout_ms`` (from ``start``, default
    now) is spent, or 0.0 for no deadline (what the kernels take)."""
    if timeout_ms is None:
        return 0.0
    return (time.perf_counter() if start is None else start) + timeout_ms / 1000.0


def expansion_limit(max_expansions: int | None) -> int:
    return NO_LIMIT if max_expansions is None else int(max_expansions)


def remaining_ms(end: float) -> float:
    """Milliseconds left before the deadline ``end`` (a perf_counter value; > 0); -inf once
    the work is stopped (:mod:`planner_core.clock`)."""
    return (end - clock()) * 1000.0


def spent(status: int, details: dict[str, Any]) -> Timeout:
    """The TIMEOUT error for a kernel that stopped with ``status`` (EXPANSION_LIMIT or
    TIMED_OUT); ``details`` gain the reason."""
    reason = "max_expansions" if status == EXPANSION_LIMIT else "timeout_ms"
    return Timeout(f"planning budget spent ({reason})", {**details, "reason": reason})
