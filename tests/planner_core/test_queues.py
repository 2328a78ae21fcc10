"""The open lists on their own: the binary heap and the radix heap, against sorting."""
import numpy as np

from planner_core.search.heap import grow, heap_pop, heap_push, new_heap
from planner_core.search.radix import BUCKETS, KEY_MASK, grow_pool, new_pool, radix_pop, radix_push


def bits(x: float) -> np.uint64:
    return np.array([x], np.float64).view(np.uint64)[0]


def test_heap_pops_in_key_order_and_grows():
    rng = np.random.default_rng(1)
    keys, nodes = new_heap(8)
    values = rng.random(500) * 100
    size = 0
    for i, k in enumerate(values):
        if size == keys.shape[0]:
            keys, nodes = grow(keys, nodes)
        size = heap_push(keys, nodes, size, k, i)
    out = []
    while size:
        node, key, size = heap_pop(keys, nodes, size)
        assert values[node] == key
        out.append(key)
    assert out == sorted(values.tolist())


def _radix():
    return np.full(BUCKETS, -1, np.int64), np.zeros(BUCKETS, np.int64)


def test_radix_heap_is_monotone_sorted_with_interleaved_pushes():
    """Dijkstra's pattern: pop the smallest, push keys no smaller than it."""
    rng = np.random.default_rng(2)
    rk, rn, rx = new_pool(4)
    head, count = _radix()
    free, used, last, live = -1, 0, np.uint64(0), 0
    pushed = {}
    reference = []
    for i in range(20):
        k = float(rng.integers(0, 50))
        if free < 0 and used == rk.shape[0]:
            rk, rn, rx = grow_pool(rk, rn, rx)
        free, used = radix_push(rk, rn, rx, head, count, free, used, last, bits(k), i)
        pushed[i], live = k, live + 1
        reference.append(k)
    popped = []
    node_id = 20
    while live:
        node, free, last = radix_pop(rk, rn, rx, head, count, free, last)
        last = np.uint64(last)               # numba hands it back as a Python int
        live -= 1
        popped.append(pushed[node])
        if node_id < 400:                         # push a few keys >= the popped one
            for _ in range(2):
                k = pushed[node] + float(rng.integers(0, 30))
                if free < 0 and used == rk.shape[0]:
                    rk, rn, rx = grow_pool(rk, rn, rx)
                free, used = radix_push(rk, rn, rx, head, count, free, used, last, bits(k),
                                        node_id)
                pushed[node_id], live, node_id = k, live + 1, node_id + 1
    assert popped == sorted(popped)             # never out of order
    assert len(popped) == len(pushed)


def test_radix_heap_pops_equal_keys_newest_first():
    rk, rn, rx = new_pool(16)
    head, count = _radix()
    free, used, last = -1, 0, np.uint64(0)
    for i in range(5):
        free, used = radix_push(rk, rn, rx, head, count, free, used, last, bits(7.0), i)
    order = []
    for _ in range(5):
        node, free, last = radix_pop(rk, rn, rx, head, count, free, last)
        last = np.uint64(last)
        order.append(node)
    assert order == [4, 3, 2, 1, 0]


def test_radix_keys_merge_only_rounding_noise():
    a, b = bits(10.0), bits(10.0 * (1 + 1e-15))
    assert (a & KEY_MASK) == (b & KEY_MASK)          # rounding noise shares a key
    assert (bits(10.0) & KEY_MASK) != (bits(10.0 + 1e-9) & KEY_MASK)
