"""The service's budgets: the planning time a request may spend (``timeout_ms``, default
and maximum from the settings; the maximum is checked by the request models), counted
from when its work starts, and the path points one answer may carry."""
from __future__ import annotations

import threading
import time
from typing import Any

from planner_core.budget import Deadline
from planner_core.errors import PlanningError, Timeout

from .errors import AnswerTooLarge


class TimeBudget:
    """A request's planning time: its ``field`` (``timeout_ms``, a fleet's
    ``time_limit_ms``, a step's ``budget_ms``) with the service's default, counted from
    :meth:`start`, when the request's work starts on its thread: loading its map is spent
    from it; waiting for a thread, or for kernels to compile (:meth:`exclude`), is not.
    It becomes one :class:`~planner_core.budget.Deadline`, which the library takes down to
    the kernels; the library's TIMEOUT names the deadline, and :meth:`terms` names it by
    the field again."""

    def __init__(self, default_ms: float, field: str = "timeout_ms"):
        self.default_ms, self.field = default_ms, field
        self.began: float | None = None
        #: the budget the request's deadline was made from, ms (:meth:`of`)
        self.ms: float | None = None

    def start(self) -> None:
        self.began = time.perf_counter()

    def exclude(self, seconds: float) -> None:
        """Leave ``seconds`` just spent (compiling kernels) off the budget."""
        if self.began is not None:
            self.began += seconds

    def deadline(self, ms: float) -> Deadline:
        """The deadline ``ms`` milliseconds after the request's work started."""
        return Deadline.after_ms(ms, self.began)

    def of(self, options: dict[str, Any], default_ms: float | None = None) -> Deadline:
        """The deadline of the request's budget in ``options`` (the service's default, or
        ``default_ms``, when they name none); none when it is malformed (the library's
        option parser then says what is wrong)."""
        t = options.get(self.field)
        if t is None:
            t = self.default_ms if default_ms is None else default_ms
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not t > 0:
            return Deadline()
        self.ms = float(t)
        return self.deadline(t)

    def left(self, deadline: Deadline) -> Deadline:
        """``deadline``, or TIMEOUT when it is spent before a plan starts (a batch's later
        rows)."""
        if deadline.expired():
            raise Timeout("the request's planning budget was spent before this plan "
                          "started", {"reason": f"request {self.field}"})
        return deadline

    def terms(self, e: PlanningError) -> PlanningError:
        """A library error in the request's terms: a TIMEOUT whose deadline ran out names
        the request's budget field, and its details carry the budget it had (ms)."""
        if not isinstance(e, Timeout):
            return e
        if e.details.get("reason") == "deadline":
            e.details["reason"] = self.field
            e.message = e.message.replace("deadline", self.field)
            e.args = (e.message,)
        if e.details.get(self.field, 0) is None:
            e.details[self.field] = self.ms
        return e


class AnswerBudget:
    """The path points one answer may carry (``max_answer_points``), shared by its rows."""

    def __init__(self, limit: int, hint: str | None = None):
        self.left, self.limit = limit, limit
        self.hint = hint or ("ask with compress_path: true (the points where the path "
                             "turns), without include_expanded, or split it")
        self._lock = threading.Lock()

    def take(self, n: int) -> None:
        with self._lock:
            self.left -= n
            if self.left < 0:
                raise AnswerTooLarge(
                    f"the answer would carry more than {self.limit} path points; "
                    + self.hint,
                    {"max_answer_points": self.limit, "points": self.limit - self.left})
