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


def test_a_closed_pool_starts_again_with_its_next_task():
    pool = FairPool(2, "restart-test")
    assert pool.submit_all(lambda x: x + 1, [1])[0].result(10) == 2
    pool.close()
    assert [f.result(10) for f in pool.submit_all(lambda x: x + 1, [5, 6])] == [6, 7]
    pool.close()


def test_an_app_serves_again_after_its_lifespan_ended(tmp_path):
    """Lifespan closes the app's threads; a second lifespan of the same app (test clients,
    schemathesis) starts them again and every kind of work still runs."""
    from tests.helpers.api import ROWS, Settings, TestClient, create_app
    MAP = {"format": "rows", "rows": ROWS}
    app = create_app(Settings(data_dir=tmp_path / "d", warm_up=False))
    query = {"map": MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}
    for _ in range(3):
        with TestClient(app) as c:
            assert c.post("/v1/plan", json={**query, "algorithm": "astar"}).status_code == 200
            assert c.post("/v1/plan/batch", json={"map": MAP, "queries": [
                {"start": query["start"], "goal": query["goal"]}]}).status_code == 200
            job = c.post("/v1/jobs", json={"kind": "plan", "request": query})
            assert job.status_code == 202
            deadline = time.monotonic() + 30
            while c.get(job.headers["location"]).json()["status"] not in ("done", "failed"):
                assert time.monotonic() < deadline
                time.sleep(0.02)
            assert c.get(job.headers["location"]).json()["status"] == "done"
            assert c.put("/v1/maps/again", json={"map": MAP}).status_code == 200


def test_admission_is_bounded_per_kind_and_always_released():
    import asyncio

    import pytest

    from app.errors import Overloaded
    from app.scheduler import Scheduler

    s = Scheduler(concurrency=1, queue_limit=1)          # two admissions of each kind

    async def scenario():
        async with s.admit("bulk"), s.admit("bulk"):
            with pytest.raises(Overloaded) as e:
                async with s.admit("bulk"):
                    pass
            assert e.value.details == {"in_flight": 2, "limit": 2, "kind": "bulk"}
            async with s.admit("interactive"):           # the other kind has its own
                assert s.admitted == 3 and not s.idle()
        with pytest.raises(RuntimeError):
            async with s.admit("interactive"):
                raise RuntimeError("the work failed")
        assert s.in_flight == {"interactive": 0, "bulk": 0} and s.idle()
    asyncio.run(scenario())


def test_a_pools_threads_run_its_initializer_and_hand_back_errors():
    seen = []
    pool = FairPool(2, "init-test", thread_init=lambda: seen.append(threading.current_thread().name))
    futures = pool.submit_all(lambda x: 1 // x, [1, 0, 2])
    assert futures[0].result(10) == 1 and futures[2].result(10) == 0
    assert isinstance(futures[1].exception(10), ZeroDivisionError)
    pool.close()
    assert seen and all(n.startswith("init-test") for n in seen)
