"""A request's time budget counts from when its work starts (its map loading included),
leaves compiling off, and says TIMEOUT once spent; the clock the kernels read is spent at
once by a stop event."""
import math
import threading
import time

import pytest

from app.budgets import TimeBudget
from planner_core.clock import clock, stopped, stopped_by
from planner_core.errors import Timeout


def test_the_budget_counts_from_the_start_of_the_work():
    b = TimeBudget(default_ms=500.0)
    b.start()
    time.sleep(0.05)                                              # a map loading
    assert 0 < b.of({"timeout_ms": 200}).remaining_ms() <= 150.0
    assert b.of({}).remaining_ms() <= 450.0                       # the default
    b.field = "time_limit_ms"
    assert b.of({}, 1000.0).remaining_ms() <= 950.0
    assert b.of({"time_limit_ms": 200}).remaining_ms() <= 150.0
    b.exclude(10.0)                                               # compiling, 10 s
    assert b.of({"time_limit_ms": 200}).remaining_ms() > 200.0
    assert math.isinf(b.of({"time_limit_ms": "x"}).at)            # the planner says why


def test_a_spent_budget_is_a_timeout_in_the_request_terms():
    b = TimeBudget(default_ms=500.0)
    b.start()
    time.sleep(0.02)
    with pytest.raises(Timeout) as e:
        b.left(b.of({"timeout_ms": 5}))
    assert e.value.details["reason"] == "request timeout_ms"
    core = Timeout("planning budget spent (deadline)", {"reason": "deadline"})
    b.field = "time_limit_ms"
    named = b.terms(core)
    assert named.details["reason"] == "time_limit_ms" and "time_limit_ms" in named.message
    assert b.terms(Timeout("x", {"reason": "max_expansions"})).details["reason"] == \
        "max_expansions"


def test_a_stop_event_spends_the_clock_in_its_context_only():
    stop, seen = threading.Event(), []
    with stopped_by(stop):
        assert clock() < math.inf and not stopped()
        stop.set()
        assert clock() == math.inf and stopped()
        other = threading.Thread(target=lambda: seen.append(clock()))
        other.start()
        other.join()
    assert seen[0] < math.inf                                     # another thread's work
    assert clock() < math.inf and not stopped()                   # after the block
