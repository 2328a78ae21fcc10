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
    assert b.apply({})["timeout_ms"] == pytest.approx(500.0, abs=1.0)   # not started: all
    b.start()
    time.sleep(0.05)                                              # a map loading
    left = b.apply({"timeout_ms": 200})["timeout_ms"]
    assert 0 < left <= 150.0
    assert b.apply({}, "time_limit_ms", 1000.0)["time_limit_ms"] <= 950.0
    b.exclude(10.0)                                               # compiling, 10 s
    assert b.apply({"timeout_ms": 200})["timeout_ms"] > 200.0
    assert b.apply({"timeout_ms": "x"}) == {"timeout_ms": "x"}    # the planner says why


def test_a_spent_budget_is_a_timeout():
    b = TimeBudget(default_ms=500.0)
    b.start()
    time.sleep(0.02)
    with pytest.raises(Timeout):
        b.apply({"timeout_ms": 5})
    assert 0 < b.end({"timeout_ms": 5}) < time.perf_counter()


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
