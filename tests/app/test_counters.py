"""VDA 5050 header counters (finding 3 of issue 35): named by digests, scoped by API key,
forgotten when unused, bounded per key, on the data directory and on a real Redis."""
import os
import time

import pytest

from app.errors import QuotaExceeded
from app.store import FileBackend, files, redis_store
from app.store.counters import counter_names
from tests.helpers.redis_server import running_redis


@pytest.fixture(params=["files", "redis"])
def backend(request, tmp_path):
    if request.param == "files":
        yield FileBackend(tmp_path)
        return
    with running_redis(tmp_path / "redis") as server:
        b = redis_store.RedisBackend(server.url)
        yield b
        b.close()


def next_id(backend, scope, key):
    return backend.next_ids(scope, [key])[0]


def stored_bytes(backend) -> int:
    if isinstance(backend, FileBackend):
        return sum(f.stat().st_size + len(f.name) for f in
                   (backend.dir / "counters").rglob("*") if f.is_file())
    return sum(len(k) + (backend.r.memory_usage(k) or 0) for k in backend.r.keys("*"))


def test_a_huge_serial_number_costs_the_store_a_few_bytes(backend):
    ids = [next_id(backend, *counter_names("key-a", "vda/order/m/" + "r" * 10_000_000))
           for _ in range(3)]
    assert ids == [0, 1, 2]
    assert stored_bytes(backend) < 2000


def test_counters_are_per_api_key(backend):
    assert [next_id(backend, *counter_names("a", "t")) for _ in range(2)] == [0, 1]
    assert next_id(backend, *counter_names("b", "t")) == 0
    assert next_id(backend, *counter_names("a", "t")) == 2


def test_a_key_holds_a_bounded_number_of_counters(backend, monkeypatch):
    for module in (files, redis_store):
        monkeypatch.setattr(module, "MAX_COUNTERS", 5)
    for i in range(5):
        assert next_id(backend, *counter_names("a", f"robot-{i}")) == 0
    with pytest.raises(QuotaExceeded):
        next_id(backend, *counter_names("a", "robot-5"))
    assert next_id(backend, *counter_names("a", "robot-0")) == 1     # its own go on
    assert next_id(backend, *counter_names("b", "robot-5")) == 0     # others unaffected


def test_blocks_of_ids_are_never_handed_out_twice(backend):
    a, b = counter_names("k", "r1"), counter_names("k", "r2")
    assert next_id(backend, *a) == 0
    assert backend.next_ids(a[0], [a[1], b[1]], 100) == [1, 0]      # 1..100 and 0..99
    assert next_id(backend, *a) == 101 and next_id(backend, *b) == 100


def test_unused_counters_expire_and_free_their_place(backend, monkeypatch):
    for module in (files, redis_store):
        monkeypatch.setattr(module, "MAX_COUNTERS", 2)
        monkeypatch.setattr(module, "COUNTER_TTL_S", 1.0)
    assert next_id(backend, *counter_names("a", "r0")) == 0
    assert next_id(backend, *counter_names("a", "r1")) == 0
    if isinstance(backend, FileBackend):       # age the files instead of waiting
        for f in (backend.dir / "counters").rglob("*"):
            if f.is_file():
                os.utime(f, (time.time() - 5, time.time() - 5))
    else:
        assert 0 < backend.r.pttl("planner:id:%s:%s" % counter_names("a", "r0")) <= 1000
        time.sleep(1.2)
    assert next_id(backend, *counter_names("a", "r2")) == 0          # room again
    assert next_id(backend, *counter_names("a", "r0")) == 0          # started over
