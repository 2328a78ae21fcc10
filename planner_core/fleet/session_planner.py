"""What a fleet session plans with on one map version: the lifelong planner (its distance
tables) and the map's connected regions, kept per session by :class:`SessionPlanners`
(a process keeps them between steps; the session's stored state does not hold them)."""
from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np
from scipy import ndimage

from ..errors import InvalidRequest
from ..grid import Grid
from .goal_tables import DEFAULT_BYTES, bytes_needed
from .graph import fleet_grid
from .lifelong import LifelongPlanner

#: rollout steps the planner looks ahead (at least the window)
HORIZON = 5


class SessionPlanner:
    """The planner of one session on one map version, with the regions of its free
    cells (``regions[y, x]``: 0 blocked, else the connected part's label); ``lock``: one
    step at a time plans with it."""

    def __init__(self, grid: Grid, robots: int, model: str, window: int,
                 kept: tuple[tuple[int, int], ...], rollouts: int, table_bytes: int):
        fg = fleet_grid(grid, kept=kept)
        check_tables(fg.size, robots, table_bytes)
        self.regions, _ = ndimage.label(~fg.blocked)
        self.planner = LifelongPlanner(fg, robots, model, follow=False,
                                       table_bytes=table_bytes,
                                       horizon=max(HORIZON, window), window=window,
                                       replan=True, rollouts=rollouts)
        self.lock = threading.Lock()

    def unreachable(self, cells: list[tuple[int, int]], robots: np.ndarray) -> str | None:
        """Why an errand's ``cells`` cannot be reached from robots at ``robots`` (``(n, 2)``
        x, y), or None: a cell off the free cells, or cells apart from each other or from
        every robot."""
        h, w = self.regions.shape
        marks = set()
        for x, y in cells:
            if not (0 <= x < w and 0 <= y < h) or self.regions[y, x] == 0:
                return f"cell {(x, y)} is blocked or outside the map"
            marks.add(int(self.regions[y, x]))
        if len(marks) > 1:
            return "its cells are not connected to each other"
        if not (self.regions[robots[:, 1], robots[:, 0]] == marks.pop()).any():
            return "no robot can reach its cells"
        return None


class SessionPlanners:
    """Planners by ``(session id, map version, kept cells)``, the least recently used
    dropped past ``size``; a session's is made on the first step a process serves."""

    def __init__(self, size: int = 16, table_bytes: int = DEFAULT_BYTES):
        self.size, self.table_bytes = size, table_bytes
        self._items: OrderedDict[tuple, SessionPlanner] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, fid: str, version: str, grid: Grid, model: str, window: int,
            robots: int, kept: tuple[tuple[int, int], ...] = (),
            rollouts: int = 0) -> SessionPlanner:
        key = (fid, version, kept)
        with self._lock:
            sp = self._items.get(key)
            if sp is not None:
                self._items.move_to_end(key)
                return sp
        sp = SessionPlanner(grid, robots, model, window, kept, rollouts, self.table_bytes)
        with self._lock:
            for k in [k for k in self._items if k[0] == fid]:
                del self._items[k]                     # the session's older versions
            self._items[key] = sp
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return sp

    def drop(self, fid: str) -> None:
        """Free session ``fid``'s planners (it ended)."""
        with self._lock:
            for k in [k for k in self._items if k[0] == fid]:
                del self._items[k]


def check_tables(vertices: int, robots: int, table_bytes: int) -> None:
    """INVALID_REQUEST unless a distance table per robot fits ``table_bytes``
    (:func:`planner_core.fleet.goal_tables.bytes_needed`)."""
    need = bytes_needed(vertices, robots)
    if need > table_bytes:
        raise InvalidRequest(
            f"{robots} robots on {vertices} free cells need {need} bytes of distance "
            f"tables, more than the {table_bytes} a session may hold: fewer robots, or a "
            "smaller map", {"robots": robots, "cells": vertices, "bytes": need,
                            "max_bytes": table_bytes})
