"""The graph a fleet moves on: the free cells of a grid as vertices, their 4 neighbours,
and each robot's distance table (the shared per-goal tables of :mod:`.goal_tables`).

A fleet is planned on the map's own cells or, with ``cell_size_m``, on a coarser grid of
robot-sized cells: a coarse cell is blocked when any fine cell in it is blocked or closer
than ``robot_radius_m`` to an obstacle (cells beyond the map count as blocked). Vertex ``v``
is cell ``cells[v]`` (``y * width + x`` on the fleet's grid).

Fleets move on 4 neighbours (the MovingAI MAPF rules): one step to a side cell, or a wait.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..clearance import inflate
from ..errors import InvalidRequest, Timeout
from ..grid import Grid
from .goal_tables import GoalTables

#: (dx, dy) of the moves (a wait is staying put)
MOVES = ((1, 0), (0, 1), (-1, 0), (0, -1))
#: distance tables of a fleet may hold at most this many bytes (robots x vertices x 2,
#: or 4 on maps of 65,535 vertices or more)
MAX_TABLE_BYTES = 1 << 30


@dataclass
class FleetGrid:
    """The free cells of the fleet's grid and their neighbours.

    ``blocked`` is the fleet's grid (bool ``[row, col]``); ``cells`` the flat cell of each
    vertex, ``vertex`` the vertex of each flat cell (-1 when blocked), ``nbrs`` ``(V, 4)``
    neighbour vertices (-1 where none). ``factor`` is the side of a fleet cell in map
    cells (1 without coarsening).
    """
    blocked: np.ndarray
    cells: np.ndarray
    vertex: np.ndarray
    nbrs: np.ndarray
    factor: int
    grid: Grid
    height: int = field(init=False)
    width: int = field(init=False)

    def __post_init__(self):
        self.height, self.width = self.blocked.shape

    @property
    def size(self) -> int:
        return len(self.cells)

    def vertex_of(self, x: int, y: int) -> int:
        return int(self.vertex[y * self.width + x])

    def xy(self, v: np.ndarray) -> np.ndarray:
        """``(..., 2)`` fleet-grid cells ``(x, y)`` of vertices."""
        c = self.cells[v]
        return np.stack([c % self.width, c // self.width], axis=-1)

    def world(self, xy: np.ndarray) -> np.ndarray:
        """Metres (ROS map frame) of the centres of fleet cells ``(..., 2)``."""
        k = self.factor
        wx, wy = self.grid.to_world(xy[..., 0] * k + k / 2.0, xy[..., 1] * k + k / 2.0)
        return np.stack([wx, wy], axis=-1)


def coarse_factor(grid: Grid, cell_size_m: float | None) -> int:
    """Map cells per side of a fleet cell for ``cell_size_m`` (1 without it)."""
    if cell_size_m is None:
        return 1
    if grid.resolution is None:
        raise InvalidRequest("cell_size_m needs a map with a resolution",
                             {"option": "cell_size_m"})
    side = max(grid.width, grid.height) * grid.resolution
    if not (isinstance(cell_size_m, (int, float)) and math.isfinite(cell_size_m)
            and grid.resolution <= cell_size_m <= side):
        raise InvalidRequest("cell_size_m must be a number of metres from the map's "
                             "resolution to its longer side",
                             {"option": "cell_size_m", "value": cell_size_m,
                              "resolution": grid.resolution, "max": side})
    return max(1, round(cell_size_m / grid.resolution))


def fleet_grid(grid: Grid, *, cell_size_m: float | None = None,
               robot_radius_m: float | None = None, allow_unknown: bool = False,
               deadline: float = 0.0, kept: tuple[tuple[int, int], ...] = ()) -> FleetGrid:
    """The fleet's graph for a map and its options. ``robot_radius_m`` is at most the
    map's longer side, and its inflation keeps ``deadline`` (a perf_counter value, 0:
    none; TIMEOUT past it). ``kept``: map cells ``(x, y)`` taken as free whatever the map
    says (a fleet session's robots that stood there when an edit blocked them)."""
    obstacles = grid.impassable(allow_unknown)
    if kept:
        obstacles = obstacles.copy()
        for x, y in kept:
            obstacles[y, x] = False
    if robot_radius_m:
        if grid.resolution is None:
            raise InvalidRequest("robot_radius_m needs a map with a resolution",
                                 {"option": "robot_radius_m"})
        side = max(grid.width, grid.height) * grid.resolution
        if robot_radius_m > side:
            raise InvalidRequest("robot_radius_m may be at most the map's longer side",
                                 {"option": "robot_radius_m", "value": robot_radius_m,
                                  "max": side})
        obstacles = inflate(obstacles, robot_radius_m / grid.resolution, deadline)
        if obstacles is None:
            raise Timeout("the deadline was spent on the robots' clearance",
                          {"reason": "deadline"})
    k = coarse_factor(grid, cell_size_m)
    if k > 1:
        h, w = -(-grid.height // k), -(-grid.width // k)
        padded = np.ones((h * k, w * k), bool)
        padded[:grid.height, :grid.width] = obstacles
        obstacles = padded.reshape(h, k, w, k).any(axis=(1, 3))
    h, w = obstacles.shape
    free = ~obstacles.ravel()
    cells = np.flatnonzero(free)
    vertex = np.full(h * w, -1, np.int64)
    vertex[cells] = np.arange(len(cells))
    return FleetGrid(obstacles, cells, vertex, _neighbours(obstacles, cells, vertex), k, grid)


def _neighbours(blocked: np.ndarray, cells: np.ndarray, vertex: np.ndarray) -> np.ndarray:
    h, w = blocked.shape
    x, y = cells % w, cells // w
    out = np.full((len(cells), len(MOVES)), -1, np.int64)
    for d, (dx, dy) in enumerate(MOVES):
        tx, ty = x + dx, y + dy
        ok = (0 <= tx) & (tx < w) & (0 <= ty) & (ty < h)
        ok[ok] = ~blocked[ty[ok], tx[ok]]
        out[ok, d] = vertex[ty[ok] * w + tx[ok]]
    return out


def distance_tables(fg: FleetGrid, goals: np.ndarray, deadline: float = 0.0,
                    max_bytes: int = MAX_TABLE_BYTES) -> tuple[np.ndarray, int]:
    """``([robot, vertex], unreachable)``: each robot's step distance to its (distinct)
    goal, and the entry of vertices that cannot reach it; ``uint16`` (``int32`` where a
    shortest path could reach 65,535 moves), from the shared per-goal tables
    (:mod:`.goal_tables`).
    INVALID_REQUEST past ``max_bytes``; TIMEOUT past ``deadline`` (a perf_counter value,
    0: none)."""
    try:
        tables = GoalTables(fg.nbrs, len(goals), max_bytes)
    except ValueError as e:
        raise InvalidRequest(f"{e}: plan on robot-sized cells (cell_size_m)",
                             {"robots": len(goals), "cells": fg.size,
                              "max_table_bytes": max_bytes}) from None
    slots = tables.slots(np.asarray(goals, np.int64), deadline)
    if (slots < 0).any():
        raise Timeout("the deadline was spent on the robots' distance tables",
                      {"reason": "deadline", "tables_done": int((slots >= 0).sum())})
    if np.array_equal(slots, np.arange(len(goals))):
        return tables.slab[:len(goals)], tables.unreachable
    return tables.slab[slots], tables.unreachable
