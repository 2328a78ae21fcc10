"""A binary min-heap on parallel arrays ``(keys float64, nodes int64)``, for numba kernels.

``ARITY`` children per node: 2, or what ``PLANNER_HEAP_ARITY`` says when the kernels are
compiled (the open-list study of ``planner bench peers`` compiles them with 4 in a fresh
numba cache: a cached kernel keeps the arity it was compiled with).

Stale entries are left in place (lazy deletion): kernels skip nodes already closed when
popped. Ties are not ordered here: the kernels keep equal-key successors on a LIFO stack,
which is what makes deeper nodes win ties. The arrays grow fourfold, so memory follows
the frontier, not the map.
"""
import os

import numpy as np
from numba import njit

#: keys closer than this count as equal (the kernels' tie stack)
EPS = 1e-9
#: how many times larger an open list becomes when it is full
GROWTH = 4
#: children per heap node (a compile-time constant of the kernels)
ARITY = int(os.environ.get("PLANNER_HEAP_ARITY", "2"))


def new_heap(capacity: int = 1024):
    """Empty heap arrays ``(keys, nodes)``."""
    return np.empty(capacity, np.float64), np.empty(capacity, np.int64)


@njit(cache=True, nogil=True)
def grow(keys, nodes):
    """The heap arrays at four times the capacity (a kernel that runs out of room starts
    its search again: fourfold keeps the restarts few)."""
    n = keys.shape[0]
    k2 = np.empty(GROWTH * n, np.float64)
    n2 = np.empty(GROWTH * n, np.int64)
    k2[:n] = keys
    n2[:n] = nodes
    return k2, n2


@njit(cache=True, nogil=True)
def heap_push(keys, nodes, size, key, node):
    """Push one entry and return the new size; the arrays must not be full (kernels return
    NEED_SPACE instead, and their caller grows them)."""
    i = size
    while i > 0:
        p = (i - 1) >> 1 if ARITY == 2 else (i - 1) // ARITY
        if key < keys[p]:
            keys[i] = keys[p]
            nodes[i] = nodes[p]
            i = p
        else:
            break
    keys[i] = key
    nodes[i] = node
    return size + 1


@njit(cache=True, nogil=True)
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
            c = ARITY * i + 1
            if c >= size:
                break
            if ARITY == 2:                # a constant: the other branch compiles away
                if c + 1 < size and keys[c + 1] < keys[c]:
                    c += 1
            else:
                for k in range(c + 1, min(c + ARITY, size)):
                    if keys[k] < keys[c]:
                        c = k
            if keys[c] < lk:
                keys[i] = keys[c]
                nodes[i] = nodes[c]
                i = c
            else:
                break
        keys[i] = lk
        nodes[i] = ln
    return node, key, size
