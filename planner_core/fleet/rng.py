"""The fleet solvers' random numbers: xorshift64* states (``uint64[1]`` arrays) that the
compiled code advances, so every run is reproducible from its seed."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def rand(rng):
    """A uniform float in [0, 1) from the xorshift64* state ``rng[0]`` (advanced)."""
    x = rng[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    rng[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) / 9007199254740992.0


def seed_state(seed: int) -> np.ndarray:
    """An xorshift64* state for ``seed`` (never zero)."""
    x = (int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % (1 << 64)
    return np.array([x or 1], np.uint64)


@njit(cache=True, nogil=True, inline="always")
def shuffle(a, n, rng):
    """Shuffle ``a[:n]`` in place (Fisher-Yates) with the state ``rng``."""
    for k in range(n - 1, 0, -1):
        b = int(rand(rng) * (k + 1))
        x = a[k]
        a[k] = a[b]
        a[b] = x
