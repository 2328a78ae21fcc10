"""A binary min-heap on parallel arrays ``(keys float64, nodes int64)``, for numba kernels.

Stale entries are left in place (lazy deletion): kernels skip nodes already closed when
popped. Ties are not ordered here: the kernels keep equal-key successors on a LIFO stack,
which is what makes deeper nodes win ties. The arrays grow by doubling, so memory follows
the frontier, not the map.
"""
import numpy as np
from numba import njit

#: keys closer than this count as equal (the kernels' tie stack)
EPS = 1e-9


def new_heap(capacity: int = 1024):
    """Empty heap arrays ``(keys, nodes)``."""
    return np.empty(capacity, np.float64), np.empty(capacity, np.int64)


@njit(cache=True)
def grow(keys, nodes):
    """The heap arrays at twice the capacity."""
    n = keys.shape[0]
    k2 = np.empty(2 * n, np.float64)
    n2 = np.empty(2 * n, np.int64)
    k2[:n] = keys
    n2[:n] = nodes
    return k2, n2


@njit(cache=True)
def heap_push(keys, nodes, size, key, node):
    """Push one entry and return the new size; the arrays must not be full (kernels return
    NEED_SPACE instead, and their caller grows them)."""
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if key < keys[p]:
            keys[i] = keys[p]
            nodes[i] = nodes[p]
            i = p
        else:
            break
    keys[i] = key
    nodes[i] = node
    return size + 1


@njit(cache=True)
def heap_pop(keys, nodes, size):
    """Remove the first entry; returns ``(node, key, new_size)``. ``size`` must be > 0."""
    node = nodes[0]
    key = keys[0]
    size -= 1
    if size > 0:
        lk = keys[size]
        ln = nodes[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and keys[c + 1] < keys[c]:
                c += 1
            if keys[c] < lk:
                keys[i] = keys[c]
                nodes[i] = nodes[c]
                i = c
            else:
                break
        keys[i] = lk
        nodes[i] = ln
    return node, key, size
