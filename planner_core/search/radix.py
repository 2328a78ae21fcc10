"""A radix heap (Ahuja, Mehlhorn, Orlin, Tarjan 1990) for kernels whose keys never
decrease: Dijkstra, A* and JPS with a consistent heuristic.

Keys are non-negative float64 read as uint64 bits (order-preserving). An entry sits in
bucket ``b`` = 64 − leading zeros of (its key XOR the last popped key), 0 when equal.
Popping from an empty bucket 0 takes the smallest key of the first non-empty bucket as the
new "last" and redistributes that bucket into lower ones; each entry moves at most 64
times, so push is O(1) and pop amortised O(1). Bucket 0 is LIFO, so equal keys come out
newest (deepest) first. Entries live in a pool of parallel arrays (``keys``, ``nodes``,
``nexts``) linked per bucket, with a free list; the pool is kept between searches. The
kernel allocates the bucket heads and counts and keeps the scalar state (free-list head,
entries used, last key) in its locals, which these functions take and return: state kept
in arrays, or arrays reassigned inside the loop, made searches several times slower.
"""
import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import leading_zeros

from .heap import GROWTH

BUCKETS = 65
#: keys are compared on their top 52 bits: values equal to 1e-12 relative (rounding noise)
#: share a key, so the LIFO bucket breaks their tie; no distinct path costs merge
KEY_MASK = np.uint64(0xFFFFFFFFFFFFF000)


def new_pool(capacity: int = 4096):
    """Empty pool arrays ``(keys uint64, nodes int64, nexts int64)``."""
    return (np.empty(capacity, np.uint64), np.empty(capacity, np.int64),
            np.empty(capacity, np.int64))


@njit(cache=True, nogil=True)
def grow_pool(keys, nodes, nexts):
    """The pool at four times the capacity (as :func:`.heap.grow`)."""
    n = keys.shape[0]
    k2 = np.empty(GROWTH * n, np.uint64)
    n2 = np.empty(GROWTH * n, np.int64)
    x2 = np.empty(GROWTH * n, np.int64)
    k2[:n] = keys
    n2[:n] = nodes
    x2[:n] = nexts
    return k2, n2, x2


@njit(cache=True, nogil=True)
def bucket_of(key, last):
    x = key ^ last
    return 0 if x == 0 else 64 - int(leading_zeros(x))


@njit(cache=True, nogil=True)
def radix_push(keys, nodes, nexts, head, count, free, used, last, key, node):
    """Push ``node`` with float-bits ``key``; returns ``(free, used)``. The pool must have
    room: ``free >= 0 or used < keys.shape[0]`` (kernels return NEED_SPACE otherwise)."""
    key &= KEY_MASK
    if key < last:          # only rounding can undercut the last popped key
        key = last
    if free >= 0:
        j = free
        free = nexts[j]
    else:
        j = used
        used += 1
    b = bucket_of(key, last)
    keys[j] = key
    nodes[j] = node
    nexts[j] = head[b]
    head[b] = j
    count[b] += 1
    return free, used


@njit(cache=True, nogil=True)
def radix_pop(keys, nodes, nexts, head, count, free, last):
    """Remove a node of the smallest key; returns ``(node, free, last)``. Must not be
    empty."""
    if count[0] == 0:
        i = 1
        while count[i] == 0:
            i += 1
        j = head[i]
        low = keys[j]
        prev = -1
        while j >= 0:            # the smallest key, reversing the list on the way
            if keys[j] < low:
                low = keys[j]
            nxt = nexts[j]
            nexts[j] = prev
            prev = j
            j = nxt
        last = low
        head[i] = -1
        count[i] = 0
        j = prev                 # oldest first, so prepending keeps newest first
        while j >= 0:
            nxt = nexts[j]
            b = bucket_of(keys[j], last)
            nexts[j] = head[b]
            head[b] = j
            count[b] += 1
            j = nxt
    j = head[0]
    head[0] = nexts[j]
    count[0] -= 1
    nexts[j] = free
    return nodes[j], j, last
