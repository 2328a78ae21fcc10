"""Seeded random grids, free cells and MovingAI scenarios for the tests."""
from pathlib import Path

import numpy as np

from planner_core.formats.movingai import parse_scen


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
    return parse_scen(Path(path).read_text())
