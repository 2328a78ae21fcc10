"""A following fleet session's executor (:mod:`.execution`) as stored data, and its
progress calls.

A session made with ``follow`` plans windows in which robots follow one another, and
keeps them safe under delays by execution: each step stages its window in a
:class:`~.execution.DependencyExecutor`, and the dispatcher asks, at its tick rate, which
robots may go (:meth:`SessionExecution.progress`), telling each robot's progress as the
count of actions it has finished since the session began. A report is idempotent (a
count below the one known is ignored), so a retry, or a report that arrives late, changes
nothing.

:class:`SessionExecution` is the executor's state in map cells (flat ``y * width + x``),
so it outlives a map version, with what a progress call needs beside it (the robots' ids,
the map version and kept cells, the model and window): a store keeps it apart from the
session's state, and a progress call reads and writes only it, so it may run while a step
plans. A step plans from where the staged actions end (:attr:`SessionExecution.predicted`,
which no progress call changes) and stages its window on the newest state when it is done.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import orjson

from ..errors import InvalidRequest, ObservationConflict
from ..grid import Grid, MapSource
from .execution import DependencyExecutor
from .graph import FleetGrid, fleet_grid
from .lifelong import SessionPlanners
from .models import ACTIONS, F, R, C, ROTATION

#: the stored arrays, in order (:meth:`.execution.DependencyExecutor.export`); those that
#: hold cells
ARRAYS = ("pos", "head", "done", "pred_pos", "pred_head", "count", "staged", "cells",
          "lens", "robots")
CELLS = ("pos", "pred_pos", "cells")
#: staged actions a robot may hold
CAPACITY = 16
#: a heading's (or an omni move's) step in x and y (0 east, 1 south, 2 west, 3 north)
DX, DY = (1, 0, -1, 0), (0, 1, 0, -1)


def walk(model: int, width: int, cell: int, head: int, actions: list[int]) -> list[int]:
    """The flat cells a robot at ``cell`` heading ``head`` goes through doing ``actions``
    (``cell`` first, then each cell it enters)."""
    out = [cell]
    for a in actions:
        if model == ROTATION:
            if a == R:
                head = (head + 1) % 4
            elif a == C:
                head = (head + 3) % 4
            if a != F:
                continue
            d = head
        elif a < 4:
            d = a
        else:
            continue
        cell += DX[d] + DY[d] * width
        out.append(cell)
    return out


@dataclass
class SessionExecution:
    """A following session's executor state. ``step``: the last step staged (-1: none);
    ``arrays``: :meth:`~.execution.DependencyExecutor.export`'s, cells as flat map
    cells."""
    ids: list[str]
    model: int
    window: int
    width: int
    map_version: str
    kept: list[list[int]]
    arrays: dict[str, np.ndarray]
    step: int = -1
    _index: dict[str, int] | None = field(default=None, repr=False, compare=False)

    @classmethod
    def start(cls, ids: list[str], model: int, window: int, width: int, map_version: str,
              cells: list[list[int]], heads: list[int]) -> "SessionExecution":
        """Robots standing at ``cells`` (``(x, y)``) with ``heads``, nothing staged."""
        n = len(ids)
        flat = np.array([y * width + x for x, y in cells], np.int64)
        zero = np.zeros(n, np.int64)
        arrays = {"pos": flat, "head": np.asarray(heads, np.int64), "done": zero,
                  "pred_pos": flat.copy(), "pred_head": np.asarray(heads, np.int64).copy(),
                  "count": zero.copy(), "staged": np.empty(0, np.int64), "cells": flat.copy(),
                  "lens": np.ones(n, np.int64), "robots": np.arange(n, dtype=np.int64)}
        return cls(list(ids), model, window, width, map_version, [], arrays)

    # -- storage ------------------------------------------------------------------------
    def dumps(self) -> bytes:
        head = orjson.dumps({"ids": self.ids, "model": self.model, "window": self.window,
                             "width": self.width, "map_version": self.map_version,
                             "kept": self.kept, "step": self.step,
                             "lens": [len(self.arrays[k]) for k in ARRAYS]})
        body = np.concatenate([self.arrays[k] for k in ARRAYS]).astype(np.int32)
        return zlib.compress(struct.pack("<I", len(head)) + head + body.tobytes(), 1)

    @classmethod
    def loads(cls, raw: bytes) -> "SessionExecution":
        data = zlib.decompress(raw)
        (k,) = struct.unpack_from("<I", data)
        h = orjson.loads(data[4:4 + k])
        flat = np.frombuffer(data, np.int32, offset=4 + k).astype(np.int64)
        cuts = np.cumsum([0] + h["lens"])
        arrays = {name: flat[cuts[j]:cuts[j + 1]] for j, name in enumerate(ARRAYS)}
        return cls(h["ids"], h["model"], h["window"], h["width"], h["map_version"],
                   h["kept"], arrays, h["step"])

    # -- the executor -------------------------------------------------------------------
    def executor(self, fg: FleetGrid) -> DependencyExecutor:
        """The executor on ``fg``'s vertices (every cell it holds free there: ValueError
        otherwise)."""
        state = dict(self.arrays)
        for k in CELLS:
            state[k] = fg.vertex[state[k]]
            if (state[k] < 0).any():
                raise ValueError("the executor holds cells this graph blocks")
        return DependencyExecutor.restore(fg.nbrs, state, self.window, CAPACITY, self.model)

    def keep(self, ex: DependencyExecutor, fg: FleetGrid) -> None:
        """Take ``ex``'s state (on ``fg``'s vertices) as this one's."""
        state = ex.export()
        for k in CELLS:
            state[k] = fg.cells[state[k]]
        self.arrays = state

    @property
    def predicted(self) -> tuple[np.ndarray, np.ndarray]:
        """Where each robot's staged actions end: cells ``(n, 2)`` ``(x, y)`` and
        headings."""
        p = self.arrays["pred_pos"]
        return np.stack([p % self.width, p // self.width], 1), self.arrays["pred_head"].copy()

    @property
    def now(self) -> tuple[np.ndarray, np.ndarray]:
        """Where each robot is after the actions it finished: cells ``(n, 2)``, headings."""
        p = self.arrays["pos"]
        return np.stack([p % self.width, p // self.width], 1), self.arrays["head"].copy()

    def staged_lists(self) -> list[list[int]]:
        """Each robot's staged actions, the one under way (or next) first."""
        cuts = np.cumsum(np.concatenate([[0], self.arrays["count"]]))
        flat = self.arrays["staged"].tolist()
        return [flat[cuts[i]:cuts[i + 1]] for i in range(len(self.ids))]

    def first_moves(self) -> np.ndarray:
        """The cell ``(x, y)`` each robot's first staged action ends on (its own when that
        is no move, or none is staged): the action may be under way."""
        pos, head = self.arrays["pos"], self.arrays["head"]
        cuts = np.cumsum(np.concatenate([[0], self.arrays["count"]]))[:-1]
        has = self.arrays["count"] > 0
        a = np.full(len(pos), -1, np.int64)
        a[has] = self.arrays["staged"][cuts[has]]
        d = np.where(a == F, head, -1) if self.model == ROTATION else \
            np.where((a >= 0) & (a < 4), a, -1)
        step = np.where(d >= 0, np.take(DX, d) + np.take(DY, d) * self.width, 0)
        c = pos + step
        return np.stack([c % self.width, c // self.width], 1)

    def cells_ahead(self, counts: np.ndarray) -> np.ndarray:
        """The cells ``(x, y)`` the robots stand on and each enters by its first
        ``counts[i]`` staged actions."""
        staged, pos, head = self.staged_lists(), self.arrays["pos"], self.arrays["head"]
        flat = [c for i in range(len(self.ids)) for c in
                walk(self.model, self.width, int(pos[i]), int(head[i]),
                     staged[i][:int(counts[i])])]
        c = np.asarray(flat, np.int64)
        return np.stack([c % self.width, c // self.width], 1)

    def off_plan(self, cells: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """The robots observed at ``cells`` ``(n, 2)`` with ``heads`` neither where their
        finished actions left them nor where the first staged one ends."""
        now, now_h = self.now
        nxt = self.first_moves()
        at_now = (cells == now).all(1)
        at_next = (cells == nxt).all(1)
        if self.model == ROTATION:
            cuts = np.cumsum(np.concatenate([[0], self.arrays["count"]]))[:-1]
            has = self.arrays["count"] > 0
            a = np.full(len(now_h), -1, np.int64)
            a[has] = self.arrays["staged"][cuts[has]]
            turned = (now_h + (a == R) - (a == C)) % 4
            at_now &= heads == now_h
            at_next &= heads == turned
        return np.flatnonzero(~(at_now | at_next))

    def cut(self, grid: Grid, kept: list[list[int]], least: np.ndarray) -> None:
        """After a map edit (``grid`` the new version, ``kept`` the cells it blocks that
        stay free): each robot's staged actions end before its first move into a cell the
        version blocks, but its first ``least[i]`` (they may be under way)."""
        blocked = grid.impassable(False)
        h, w = blocked.shape
        if w != self.width or (np.concatenate([self.arrays[k] for k in CELLS]) >= h * w).any():
            raise InvalidRequest("the session's map changed size: a following session "
                                 "cannot go on across it; start a new one",
                                 {"width": w, "was": self.width})
        blocked = blocked.copy()
        for x, y in kept:
            blocked[y, x] = False
        extra = self.blocked_cells(blocked)
        union = fleet_grid(grid, kept=tuple(map(tuple, kept)) + tuple(map(tuple, extra)))
        ex = self.executor(union)
        keep = ex.count.copy()
        for i in np.flatnonzero(keep > least).tolist():
            for j, (v, _) in enumerate(ex.path(i)[1:]):
                if j >= least[i] and blocked.flat[union.cells[v]]:
                    keep[i] = j
                    break
        ex.truncate(keep)
        self.keep(ex, union)

    def blocked_cells(self, blocked: np.ndarray) -> list[list[int]]:
        """The cells ``[x, y]`` the executor holds (robots on them, staged moves into them)
        that ``blocked`` (``[y, x]``) blocks."""
        touched = np.unique(np.concatenate([self.arrays[k] for k in CELLS]))
        w = self.width
        return [[int(c % w), int(c // w)] for c in touched if blocked.flat[c]]

    def index(self) -> dict[str, int]:
        if self._index is None:
            self._index = {rid: i for i, rid in enumerate(self.ids)}
        return self._index

    # -- a progress call ----------------------------------------------------------------
    def finished(self, done: Mapping[str, int]) -> np.ndarray:
        """The actions each robot finished since this state from its reported count
        (``done``: robot id -> actions finished since the session began; robots left out,
        and counts below the known one, finished none). OBSERVATION_CONFLICT names unknown
        robots and robots that report more than they were given."""
        index = self.index()
        unknown = [rid for rid in done if rid not in index][:20]
        if unknown:
            raise ObservationConflict("progress names robots that are not the session's",
                                      {"unknown": unknown, "reason": "robots"})
        out = np.zeros(len(self.ids), np.int64)
        if done:
            rows = np.fromiter((index[r] for r in done), np.int64, len(done))
            out[rows] = np.fromiter(done.values(), np.int64, len(done))
        out = np.maximum(out - self.arrays["done"], 0)
        over = np.flatnonzero(out > self.arrays["count"])
        if len(over):
            bad = [self.ids[i] for i in over[:20]]
            raise ObservationConflict(
                f"robot(s) {', '.join(bad)} report more finished actions than they were "
                "given", {"robots": bad, "reason": "progress",
                          "given": [int(self.arrays["done"][i] + self.arrays["count"][i])
                                    for i in over[:20]]})
        return out

    def progress_on(self, fid: str, done: Mapping[str, int], maps: MapSource,
                    planners: SessionPlanners) -> dict:
        """:meth:`progress` on the graph of session ``fid``'s map version (``planners``
        keep it)."""
        grid, _ = maps.resolve(self.map_version)
        return self.progress(done, planners.graph(fid, self.map_version, grid,
                                                  tuple(map(tuple, self.kept))))

    def progress(self, done: Mapping[str, int], fg: FleetGrid) -> dict:
        """Each robot's finished actions (``done``: robot id -> count since the session
        began) in; per robot GO or STOP out, with the action it goes on with (its number
        is the robot's ``done``)."""
        finished = self.finished(done)
        ex = self.executor(fg)
        go = ex.tick(finished)
        self.keep(ex, fg)
        return self.answer(ex, go)

    def answer(self, ex: DependencyExecutor, go: np.ndarray) -> dict:
        names = ACTIONS[self.model]
        first = ex.staged[:, 0].tolist()
        return {"step": self.step, "robots": [
            {"id": rid, "go": bool(g), "done": int(d), "action": names[a] if c else None}
            for rid, g, d, a, c in zip(self.ids, go.tolist(), ex.done.tolist(), first,
                                       ex.count.tolist())]}
