"""The fair pool: requests take turns for the threads (a big batch does not starve a
single plan queued after it), and a closed pool finishes what is queued, then its
workers exit."""
import threading
import time

from app.scheduler import FairPool


def test_requests_take_turns():
    pool = FairPool(1, "fair-test")
    gate = threading.Event()
    order = []

    def task(tag):
        gate.wait(10)
        order.append(tag)

    big = pool.submit_all(task, [f"batch-{k}" for k in range(6)])
    time.sleep(0.05)                    # the worker holds batch-0, waiting on the gate
    small = pool.submit_all(task, ["plan"])
    gate.set()
    for f in big + small:
        f.result(10)
    # round robin: the plan waits for the task running and at most one more of the batch's
    # (whose queue was back in line before the plan's arrived), not for all six
    assert order[0] == "batch-0" and order.index("plan") <= 2, order
    pool.close()


def test_a_closed_pool_drains_and_its_workers_exit():
    pool = FairPool(2, "closing-test")
    futures = pool.submit_all(lambda x: x * 2, range(20))
    pool.close()
    assert [f.result(10) for f in futures] == [2 * x for x in range(20)]
    deadline = time.monotonic() + 10
    while any(t.name.startswith("closing-test") for t in threading.enumerate()):
        assert time.monotonic() < deadline, "workers still alive"
        time.sleep(0.01)
