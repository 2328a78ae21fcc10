"""The fleet layer's hash table: open addressing with linear probing on ``int64`` keys,
compiled, every function inlined where it is called.

A table is an array of keys (a power of two long, kept at most half full) beside arrays of
values; a free slot holds :data:`EMPTY` and a deleted one :data:`TOMB`, so probes run past
it. Keys are the solvers' own packings (``t * V + v`` for a vertex at a step, and so on):
their low bits are their home slot, so keys of neighbouring cells and steps share cache
lines, and a table at most half full is loaded evenly.

A *stamped* table (the search states of one space-time A*) marks its live slots with the
search's stamp instead of clearing its keys: a new search takes a new stamp.
"""
from __future__ import annotations

import numpy as np
from numba import njit

EMPTY, TOMB = -1, -2


@njit(cache=True, nogil=True)
def size_for(entries, least=2):
    """A table size (a power of two, at least ``least``) holding ``entries`` keys at most
    half full."""
    size = least
    while size < 2 * max(1, entries):
        size *= 2
    return size


@njit(cache=True, nogil=True, inline="always")
def home(key, mask):
    """The home slot of ``key``: its low bits."""
    return key & mask


@njit(cache=True, nogil=True, inline="always")
def find(keys, key):
    """The slot holding ``key``, or -1."""
    mask = keys.shape[0] - 1
    s = home(key, mask)
    while True:
        k = keys[s]
        if k == key:
            return s
        if k == EMPTY:
            return -1
        s = (s + 1) & mask


@njit(cache=True, nogil=True, inline="always")
def contains(keys, key):
    return find(keys, key) >= 0


@njit(cache=True, nogil=True, inline="always")
def get(keys, values, key):
    """The value stored under ``key``, or -1."""
    s = find(keys, key)
    return values[s] if s >= 0 else -1


@njit(cache=True, nogil=True, inline="always")
def slot_for(keys, key):
    """The slot of ``key``, or the first free one where it goes (for tables without
    deletions: nothing is moved)."""
    mask = keys.shape[0] - 1
    s = home(key, mask)
    while keys[s] != EMPTY and keys[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True, nogil=True, inline="always")
def put(keys, values, used, key, value):
    """Store ``value`` under ``key`` (in its slot when it has one, else in the first
    deleted slot of its probe); ``used[0]`` counts the slots ever taken (live and
    deleted)."""
    mask = keys.shape[0] - 1
    s = home(key, mask)
    free = -1
    while True:
        k = keys[s]
        if k == key:
            values[s] = value
            return
        if k == EMPTY:
            break
        if k == TOMB and free < 0:
            free = s
        s = (s + 1) & mask
    if free < 0:
        free = s
        used[0] += 1
    keys[free] = key
    values[free] = value


@njit(cache=True, nogil=True, inline="always")
def delete(keys, values, key):
    s = find(keys, key)
    if s >= 0:
        keys[s] = TOMB
        values[s] = -1


@njit(cache=True, nogil=True, inline="always")
def stamped_slot(keys, stamps, stamp, key):
    """In a stamped table, the slot of ``key``, or the free slot where it goes (a slot is
    live when its stamp is ``stamp``)."""
    mask = keys.shape[0] - 1
    s = home(key, mask)
    while stamps[s] == stamp and keys[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True, nogil=True)
def _fill(out, keys):
    for k in keys:
        out[slot_for(out, k)] = k


def key_set(keys) -> np.ndarray:
    """A hash set of ``int64`` keys (probe it with :func:`contains`)."""
    out = np.full(size_for(len(keys)), EMPTY, np.int64)
    _fill(out, np.asarray(keys, np.int64))
    return out


@njit(cache=True, nogil=True, inline="always")
def following(keys, key, s):
    """As a multimap (a key may stand in several slots): the next slot after ``s`` holding
    ``key``, or ``-(free slot + 2)`` where the probe ends."""
    mask = keys.shape[0] - 1
    s = (s + 1) & mask
    while True:
        k = keys[s]
        if k == key:
            return s
        if k == EMPTY:
            return -(s + 2)
        s = (s + 1) & mask


@njit(cache=True, nogil=True, inline="always")
def first(keys, key):
    """As a multimap: the first slot holding ``key``, or ``-(free slot + 2)``."""
    mask = keys.shape[0] - 1
    return following(keys, key, (home(key, mask) - 1) & mask)
