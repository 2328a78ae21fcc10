"""The clock every budget is read with: ``time.perf_counter()`` seconds, or +inf once the
work running in this context is stopped (a cancelled job). Every loop that checks a
deadline reads this clock (kernels through :func:`planner_core.search.moves.now`), so a
stop reaches each of them at its next deadline check without any loop knowing about
cancellation."""
from __future__ import annotations

import contextlib
import contextvars
import math
import threading
import time
from typing import Iterator

_stop: contextvars.ContextVar[threading.Event | None] = contextvars.ContextVar(
    "planner_stop", default=None)


def clock() -> float:
    """Seconds on the ``perf_counter`` scale; +inf once the bound stop event is set, which
    spends every deadline at once."""
    return math.inf if stopped() else time.perf_counter()


def stopped() -> bool:
    """True once the work running in this context has been stopped."""
    stop = _stop.get()
    return stop is not None and stop.is_set()


@contextlib.contextmanager
def stopped_by(event: threading.Event) -> Iterator[None]:
    """Within the block (in this thread's context), ``event`` being set spends every
    deadline the work checks."""
    token = _stop.set(event)
    try:
        yield
    finally:
        _stop.reset(token)
