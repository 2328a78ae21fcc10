"""The radix heap (Ahuja, Mehlhorn, Orlin, Tarjan 1990) of the monotone kernels: its pool
and constants. The push and pop themselves are written inline in the kernel loop
(``best_first._search_monotone``): as numba helper calls with array arguments they made the
search five times slower (reference counting on every argument, and aliasing that keeps the
state out of registers).

Keys are non-negative float64 read as uint64 bits (order-preserving). An entry sits in
bucket ``b`` = 64 − leading zeros of (its key XOR the last popped key), 0 when equal.
Popping from an empty bucket 0 takes the smallest key of the first non-empty bucket as the
new "last" and redistributes that bucket into lower ones; each entry moves at most 64
times, so push is O(1) and pop amortised O(1). Bucket 0 is LIFO, so equal keys come out
newest (deepest) first. Entries live in a pool of parallel arrays (``keys``, ``nodes``,
``nexts``) linked per bucket, with a free list; the pool is kept between searches.
"""
import numpy as np
from numba import njit

BUCKETS = 65
#: keys are compared on their top 52 bits: values equal to 1e-12 relative (rounding noise)
#: share a key, so the LIFO bucket breaks their tie; no distinct path costs merge
KEY_MASK = np.uint64(0xFFFFFFFFFFFFF000)


def new_pool(capacity: int = 4096):
    """Empty pool arrays ``(keys uint64, nodes int64, nexts int64)``."""
    return (np.empty(capacity, np.uint64), np.empty(capacity, np.int64),
            np.empty(capacity, np.int64))


@njit(cache=True)
def grow_pool(keys, nodes, nexts):
    """The pool at twice the capacity."""
    n = keys.shape[0]
    k2 = np.empty(2 * n, np.uint64)
    n2 = np.empty(2 * n, np.int64)
    x2 = np.empty(2 * n, np.int64)
    k2[:n] = keys
    n2[:n] = nodes
    x2[:n] = nexts
    return k2, n2, x2
