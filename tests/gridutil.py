"""Seeded random grids and free cells for the tests."""
import numpy as np


def random_grid(rng, h, w, density):
    """Bool ``[row, col]`` grid with each cell blocked with probability ``density``."""
    return rng.random((h, w)) < density


def free_cells(blocked, rng, k):
    """``k`` free cells ``(x, y)`` drawn with replacement."""
    ys, xs = np.nonzero(~blocked)
    idx = rng.choice(len(xs), size=k)
    return [(int(xs[i]), int(ys[i])) for i in idx]
