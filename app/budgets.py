"""The service's budgets: the planning time a request may spend (``timeout_ms``, default
and maximum from the settings; the maximum is checked by the request models) and the path
points one answer may carry."""
from __future__ import annotations

import threading
from typing import Any

from planner_core.budget import deadline, remaining_ms
from planner_core.errors import Timeout

from .errors import AnswerTooLarge


class TimeBudget:
    """A request's planning time: ``timeout_ms`` with the service's default."""

    def __init__(self, default_ms: float):
        self.default_ms = default_ms

    def apply(self, options: dict[str, Any]) -> dict[str, Any]:
        """Options with the service's default budget when they name none."""
        if options.get("timeout_ms") is None:
            return {**options, "timeout_ms": self.default_ms}
        return options

    def end(self, options: dict[str, Any]) -> float:
        """The perf_counter deadline of a whole request (compare, batch, costs); 0.0 when
        the budget is malformed (the planner then says what is wrong)."""
        t = self.apply(options)["timeout_ms"]
        ok = isinstance(t, (int, float)) and not isinstance(t, bool) and t > 0
        return deadline(t) if ok else 0.0

    @staticmethod
    def left(options: dict, end: float) -> dict | None:
        """``options`` with what is left of the request's budget, or None once spent."""
        if not end:
            return options
        ms = remaining_ms(end)
        return None if ms <= 0 else {**options, "timeout_ms": ms}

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
