"""The kernel groups' warm-up registry: a group warms once, other threads wait for it, a
warmer's own plans do not wait for themselves, and a failing warmer leaves the kernels to
compile on first use; every kernel releases the GIL."""
import importlib
import pkgutil
import threading
import time

import pytest
from numba.core.registry import CPUDispatcher as Dispatcher

import planner_core
from planner_core import compiled, warm
from planner_core.search import moves


@pytest.fixture
def fresh(monkeypatch):
    """An empty registry state for the test (the process's real one comes back after)."""
    monkeypatch.setattr(compiled, "_seconds", {})
    return monkeypatch


def test_a_group_warms_once_and_waiters_wait(fresh):
    calls, finished, returned = [], [], []

    def warmer():
        calls.append(threading.get_ident())
        assert compiled.ensure("jump") == 0.0          # its own plans: no self-wait
        time.sleep(0.2)
        finished.append(time.perf_counter())

    fresh.setitem(compiled._warmers, "jump", warmer)

    def call():
        compiled.ensure("jump")
        returned.append(time.perf_counter())

    threads = [threading.Thread(target=call) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert len(calls) == 1 and compiled.ready("jump")
    assert len(returned) == 4 and min(returned) >= finished[0]
    assert compiled.status()["jump"] is not None and compiled.status()["grid"] is None


def test_a_failing_warmer_is_logged_and_not_retried(fresh, caplog):
    calls = []

    def broken():
        calls.append(1)
        raise RuntimeError("no compiler today")

    fresh.setitem(compiled._warmers, "two_sided", broken)
    compiled.ensure("two_sided")
    compiled.ensure("two_sided")
    assert calls == [1] and compiled.ready("two_sided")
    assert "warming the two_sided kernels failed" in caplog.text


def test_unknown_groups_are_refused():
    with pytest.raises(ValueError):
        warm(["nope"])
    with pytest.raises(ValueError):
        compiled.register("nope", lambda: None)


def test_every_kernel_releases_the_gil():
    """A compiled loop that held the GIL would stall every other thread (the event loop,
    a DELETE of its own job) until it returned: each kernel is nogil. The clock is the one
    exception: it takes the GIL for the moment it reads the time (object mode)."""
    held = []
    for info in pkgutil.walk_packages(planner_core.__path__, "planner_core."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, Dispatcher) and obj.__module__ == info.name:
                if not obj.targetoptions.get("nogil") and obj is not moves.now:
                    held.append(f"{info.name}.{name}")
    assert not held, held
