"""The service's budgets: the planning time a request may spend (``timeout_ms``, default
and maximum from the settings; the maximum is checked by the request models), counted
from when its work starts, and the path points one answer may carry."""
from __future__ import annotations

import threading
import time
from typing import Any

from planner_core.budget import Deadline, deadline, remaining_ms
from planner_core.errors import Timeout

from .errors import AnswerTooLarge


class TimeBudget:
    """A request's planning time: ``timeout_ms`` (or a fleet's ``time_limit_ms``) with the
    service's default, counted from :meth:`start`, when the request's work starts on its
    thread: loading its map is spent from it; waiting for a thread, or for kernels to
    compile (:meth:`exclude`), is not."""

    def __init__(self, default_ms: float):
        self.default_ms = default_ms
        self.began: float | None = None

    def start(self) -> None:
        self.began = time.perf_counter()

    def exclude(self, seconds: float) -> None:
        """Leave ``seconds`` just spent (compiling kernels) off the budget."""
        if self.began is not None:
            self.began += seconds

    def deadline(self, ms: float) -> Deadline:
        """The deadline ``ms`` milliseconds after the request's work started."""
        return Deadline.after_ms(ms, self.began)

    def end(self, options: dict[str, Any], key: str = "timeout_ms",
            default_ms: float | None = None) -> float:
        """The perf_counter deadline of the request's ``key`` in ``options`` (the service's
        default, or ``default_ms``, when they name none); 0.0 when it is malformed (the
        planner then says what is wrong)."""
        t = options.get(key)
        if t is None:
            t = self.default_ms if default_ms is None else default_ms
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not t > 0:
            return 0.0
        return deadline(t, self.began)

    def apply(self, options: dict[str, Any], key: str = "timeout_ms",
              default_ms: float | None = None) -> dict[str, Any]:
        """The request's ``options`` with ``key`` set to what is left of its budget (see
        :meth:`end`); TIMEOUT once it is spent; a malformed budget passed on as it is."""
        end = self.end(options, key, default_ms)
        if not end:
            return options
        ms = remaining_ms(end)
        if ms <= 0:
            raise self.spent()
        return {**options, key: ms}

    @staticmethod
    def spent() -> Timeout:
        return Timeout("the request's planning budget was spent before this plan started",
                       {"reason": "request timeout_ms"})


class AnswerBudget:
    """The path points one answer may carry (``max_answer_points``), shared by its rows."""

    def __init__(self, limit: int):
        self.left, self.limit = limit, limit
        self._lock = threading.Lock()

    def take(self, n: int) -> None:
        with self._lock:
            self.left -= n
            if self.left < 0:
                raise AnswerTooLarge(
                    f"the answer would carry more than {self.limit} path points; ask with "
                    "compress_path: true (the points where the path turns), without "
                    "include_expanded, or split it",
                    {"max_answer_points": self.limit, "points": self.limit - self.left})
