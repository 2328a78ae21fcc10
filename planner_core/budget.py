"""Planning budgets: the :class:`Deadline` that carries a time budget from where it is set
to the kernels, ``max_expansions`` as the kernels take it, and the error a spent budget
raises. The one place these are turned into each other."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .clock import clock
from .errors import Timeout
from .search.moves import EXPANSION_LIMIT

#: ``max_expansions`` when there is none
NO_LIMIT = int(np.iinfo(np.int64).max)


@dataclass(frozen=True)
class Deadline:
    """When work must end: ``at`` on the :func:`~planner_core.clock.clock` scale
    (``time.perf_counter()`` seconds), +inf for none. One object carries a budget from
    where it is set (a request, a session step) to every loop that checks it."""
    at: float = math.inf

    @classmethod
    def after_ms(cls, ms: float | None, start: float | None = None) -> "Deadline":
        """``ms`` milliseconds after ``start`` (default now); None: no deadline."""
        if ms is None:
            return cls()
        return cls((time.perf_counter() if start is None else start) + ms / 1000.0)

    def remaining_ms(self) -> float:
        """Milliseconds left (<= 0 once spent; -inf once the work is stopped,
        :mod:`planner_core.clock`)."""
        return (self.at - clock()) * 1000.0

    def expired(self) -> bool:
        return clock() >= self.at

    def share(self, fraction: float) -> "Deadline":
        """The deadline ``fraction`` of what is left from now (a part of the work)."""
        t = time.perf_counter()
        return Deadline(t + fraction * max(0.0, self.at - t))

    def less(self, seconds: float) -> "Deadline":
        """``seconds`` earlier (time kept for the work after)."""
        return Deadline(self.at - seconds)

    @property
    def kernel(self) -> float:
        """What the kernels take: the perf_counter value, 0.0 for none."""
        return 0.0 if math.isinf(self.at) else self.at


def kernel_deadline(deadline: Deadline | None, timeout_ms: float | None,
                    start: float) -> float:
    """What the kernels take for the earlier of ``deadline`` and ``timeout_ms`` after
    ``start`` (a perf_counter value; 0.0: neither). A plain function: every plan calls it,
    and an object per plan costs more than the smallest plans."""
    at = math.inf if deadline is None else deadline.at
    if timeout_ms is not None:
        at = min(at, start + timeout_ms / 1000.0)
    return 0.0 if at == math.inf else at


def expansion_limit(max_expansions: int | None) -> int:
    return NO_LIMIT if max_expansions is None else int(max_expansions)


def spent(status: int, details: dict[str, Any]) -> Timeout:
    """The TIMEOUT error for a kernel that stopped with ``status`` (EXPANSION_LIMIT or
    TIMED_OUT); ``details`` gain the reason, ``max_expansions`` or ``deadline`` (a
    caller names the deadline by what set it: the service, by its request's field)."""
    reason = "max_expansions" if status == EXPANSION_LIMIT else "deadline"
    return Timeout(f"planning budget spent ({reason})", {**details, "reason": reason})
