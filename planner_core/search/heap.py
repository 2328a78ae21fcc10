"""A binary min-heap on parallel arrays, for numba kernels.

Entries are ``(key, tie, node)``; the smallest key comes first and, among keys equal
within ``1e-9``, the largest ``tie`` (kernels pass g, so deeper nodes win ties). Stale
entries are left in place (lazy deletion): kernels skip nodes already closed when popped.
The arrays grow by doubling, so memory follows the frontier, not the map.
"""
import numpy as np
from numba import njit

EPS = 1e-9


def new_heap(capacity: int = 1024):
    """Empty heap arrays ``(keys float64, ties float64, nodes int64)``."""
    return (np.empty(capacity, np.float64), np.empty(capacity, np.float64),
            np.empty(capacity, np.int64))


@njit(inline="always")
def _before(k1, t1, k2, t2):
    return k1 < k2 - EPS or (k1 <= k2 + EPS and t1 > t2)


@njit(cache=True)
def _grow(keys, ties, nodes):
    n = keys.shape[0] * 2
    k2 = np.empty(n, np.float64)
    t2 = np.empty(n, np.float64)
    n2 = np.empty(n, np.int64)
    k2[:keys.shape[0]] = keys
    t2[:keys.shape[0]] = ties
    n2[:keys.shape[0]] = nodes
    return k2, t2, n2


@njit(inline="always")
def heap_push(keys, ties, nodes, size, key, tie, node):
    """Push one entry; returns the (possibly regrown) arrays and the new size."""
    if size == keys.shape[0]:
        keys, ties, nodes = _grow(keys, ties, nodes)
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if _before(key, tie, keys[p], ties[p]):
            keys[i] = keys[p]
            ties[i] = ties[p]
            nodes[i] = nodes[p]
            i = p
        else:
            break
    keys[i] = key
    ties[i] = tie
    nodes[i] = node
    return keys, ties, nodes, size + 1


@njit(inline="always")
def heap_pop(keys, ties, nodes, size):
    """Remove the first entry; returns ``(node, key, new_size)``. ``size`` must be > 0."""
    node = nodes[0]
    key = keys[0]
    size -= 1
    if size > 0:
        lk = keys[size]
        lt = ties[size]
        ln = nodes[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and _before(keys[c + 1], ties[c + 1], keys[c], ties[c]):
                c += 1
            if _before(keys[c], ties[c], lk, lt):
                keys[i] = keys[c]
                ties[i] = ties[c]
                nodes[i] = nodes[c]
                i = c
            else:
                break
        keys[i] = lk
        ties[i] = lt
        nodes[i] = ln
    return node, key, size
