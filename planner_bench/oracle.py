"""The independent oracle: scipy's Dijkstra on a graph built here from the movement rules
of the design (8 or 4 neighbours, corner cutting on or off, cost layers), sharing no code
with the search kernels. Used by the benchmarks and the tests."""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

STRAIGHT = [(1, 0), (-1, 0), (0, 1), (0, -1)]
DIAGONAL = [(1, 1), (1, -1), (-1, 1), (-1, -1)]


def graph(blocked, connectivity=8, corner_cutting=False, cost=None, diagonal=math.sqrt(2)):
    """Sparse directed graph of the grid (node = y * width + x), built with numpy shifts
    from the design's movement rule; a diagonal step costs ``diagonal`` (× mean cell cost)."""
    h, w = blocked.shape
    free = ~np.asarray(blocked, bool)
    ys, xs = np.mgrid[0:h, 0:w]
    rows, cols, vals = [], [], []
    for dx, dy in STRAIGHT + (DIAGONAL if connectivity == 8 else []):
        tx, ty = xs + dx, ys + dy
        ok = free & (tx >= 0) & (tx < w) & (ty >= 0) & (ty < h)
        txc, tyc = np.clip(tx, 0, w - 1), np.clip(ty, 0, h - 1)
        ok &= free[tyc, txc]
        if dx and dy and not corner_cutting:
            ok &= free[ys, txc] & free[tyc, xs]
        src = (ys * w + xs)[ok]
        dst = (tyc * w + txc)[ok]
        d = diagonal if dx and dy else 1.0
        c = np.full(src.shape, d) if cost is None else d * 0.5 * (
            cost.ravel()[src] + cost.ravel()[dst])
        rows.append(src)
        cols.append(dst)
        vals.append(c)
    n = h * w
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n)).tocsr()


def distances(blocked, start, connectivity=8, corner_cutting=False, cost=None,
              diagonal=math.sqrt(2)):
    """Shortest distances (cells) from ``start`` (x, y) to every cell, [row, col]; inf where
    unreachable."""
    h, w = blocked.shape
    g = graph(blocked, connectivity, corner_cutting, cost, diagonal)
    d = dijkstra(g, directed=True, indices=start[1] * w + start[0])
    return d.reshape(h, w)
