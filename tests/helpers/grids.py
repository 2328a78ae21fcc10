"""Seeded random grids, free cells and MovingAI scenarios for the tests."""
from pathlib import Path

import numpy as np


def random_grid(rng, h, w, density):
    """Bool ``[row, col]`` grid with each cell blocked with probability ``density``."""
    return rng.random((h, w)) < density


def free_cells(blocked, rng, k):
    """``k`` free cells ``(x, y)`` drawn with replacement."""
    ys, xs = np.nonzero(~blocked)
    idx = rng.choice(len(xs), size=k)
    return [(int(xs[i]), int(ys[i])) for i in idx]


def read_scen(path):
    """MovingAI scenario rows: (start, goal, optimal length)."""
    out = []
    for line in Path(path).read_text().splitlines()[1:]:
        f = line.split("\t")
        if len(f) >= 9:
            out.append(((int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8])))
    return out
