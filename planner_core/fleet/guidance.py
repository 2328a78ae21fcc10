"""Guidance: per-cell, per-direction costs of a forward move, which the heading-aware
distance tables (:mod:`.goal_tables`) add up instead of counting steps, so that the
planners' robots keep to a traffic flow (WPPL's and EPIBT's guidance graphs; Zhang et al.,
IJCAI 2024).

A guidance is data: ``costs[v, d]``, uint16 >= 1, the cost of moving from vertex ``v`` in
direction ``d`` (0 east, 1 south, 2 west, 3 north); a quarter turn costs :data:`TURN`.
Built in (:data:`KINDS`):

- ``none``: every move costs 1, as many as steps (the distances are true step counts);
- ``rows``: alternating one-way rows and columns (row y flows east when y is even, west
  when odd; column x flows south when x is even, north when odd): a move with the flow
  costs 1, against it ``against`` (default :data:`AGAINST`);
- ``lanes``: as ``rows``, but the rows and columns that hold one-wide corridors (a
  warehouse's aisles) alternate among themselves, in order, whatever their parity; the
  others keep their parity's flow.

Or given: any ``(V, 4)`` array of positive integers (:func:`check`).
"""
from __future__ import annotations

import numpy as np

#: the cost of a quarter turn
TURN = 1
#: the default cost of a move against the flow of ``rows``
AGAINST = 3
KINDS = ("none", "rows", "lanes")
#: the largest cost a guidance may give one move
MAX_COST = 1000


def build(kind: str, cells: np.ndarray, width: int, against: int = AGAINST) -> np.ndarray:
    """The ``(V, 4)`` move costs of a built-in guidance on vertices at flat ``cells``
    (``y * width + x``), ``against``: a move against the flow (``rows``, ``lanes``); ValueError
    names the kinds when ``kind`` is unknown."""
    if kind not in KINDS:
        raise ValueError(f"unknown guidance {str(kind)[:40]!r}: one of {', '.join(KINDS)}")
    costs = np.ones((len(cells), 4), np.uint16)
    if kind == "none":
        return costs
    x, y = cells % width, cells // width
    east_rows = np.arange(int(y.max(initial=0)) + 1) % 2 == 0   # a row's flow: east, else west
    south_cols = np.arange(width) % 2 == 0                      # a column's: south, else north
    if kind == "lanes":
        free = np.zeros((len(east_rows) + 2, width + 2), bool)
        free[y + 1, x + 1] = True
        e, w = free[1:-1, 2:], free[1:-1, :-2]
        n, s = free[:-2, 1:-1], free[2:, 1:-1]
        core = free[1:-1, 1:-1]
        across = (core & e & w & ~n & ~s).any(axis=1)         # rows with a corridor
        down = (core & n & s & ~e & ~w).any(axis=0)           # columns with one
        east_rows[across] = np.arange(across.sum()) % 2 == 0
        south_cols[down] = np.arange(down.sum()) % 2 == 0
    east, south = east_rows[y], south_cols[x]
    costs[~east, 0] = against
    costs[east, 2] = against
    costs[~south, 1] = against
    costs[south, 3] = against
    return costs


def corridor_share(nbrs: np.ndarray) -> float:
    """The share of a graph's vertices (``nbrs``: ``(V, 4)``, -1 none) in one-wide
    corridors: exactly two neighbours, opposite each other (warehouse_large 0.63, the
    mazes 0.64, random-32-32-20 0.09, open and game maps below 0.01)."""
    has = nbrs >= 0
    straight = (has[:, 0] & has[:, 2]) | (has[:, 1] & has[:, 3])
    return float((straight & (has.sum(axis=1) == 2)).mean()) if len(nbrs) else 0.0


def check(costs, vertices: int) -> np.ndarray:
    """``costs`` as a ``(vertices, 4)`` uint16 array, or ValueError saying what is wrong."""
    a = np.asarray(costs)
    if a.shape != (vertices, 4) or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"a guidance is ({vertices}, 4) integers, not {a.shape} {a.dtype}")
    if a.size and (a.min() < 1 or a.max() > MAX_COST):
        raise ValueError(f"guidance costs are from 1 to {MAX_COST}")
    return a.astype(np.uint16)
