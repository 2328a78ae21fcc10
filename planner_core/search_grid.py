"""A grid as the search kernels read it: padded flat arrays (obstacles after a robot's
clearance, step costs) and what is derived from them on demand, once, under a lock (move
masks, connected regions, jump bitsets, clearance fields, the JPS+ table), patched in
place of a rebuild when a map edit changes a small window."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numba import njit

from . import budget
from .clearance import inflate
from .search.jump_table import build as build_jump_table
from .search.moves import DX, DY, TIMED_OUT, now


@njit(cache=True, nogil=True)
def _label(moves, stride, deadline):
    """Connected regions of a move mask (0 = blocked), by breadth-first search; False
    as the second value when the deadline (perf_counter, 0 = none) passed first."""
    n = moves.shape[0]
    label = np.zeros(n, np.int32)
    queue = np.empty(n, np.int32)
    off = np.empty(8, np.int64)
    for d in range(8):
        off[d] = DX[d] + DY[d] * stride
    current = 0
    popped = 0
    for s in range(n):
        if label[s] or moves[s] == 0:
            continue
        current += 1
        label[s] = current
        head, tail = 0, 1
        queue[0] = s
        while head < tail:
            u = queue[head]
            head += 1
            popped += 1
            if deadline > 0.0 and (popped & 16383) == 0 and now() > deadline:
                return label, False
            m = moves[u]
            for d in range(8):
                if (m >> d) & 1:
                    v = u + off[d]
                    if label[v] == 0:
                        label[v] = current
                        queue[tail] = v
                        tail += 1
    return label, True


def _pack_bits(lines: np.ndarray) -> np.ndarray:
    n, m = lines.shape
    words = (m + 63) // 64
    full = np.ones((n, words * 64), bool)
    full[:, :m] = lines
    return np.packbits(full, axis=1, bitorder="little").view("<u8").copy()


def spent(stage: str) -> Exception:
    return budget.spent(TIMED_OUT, {"stage": stage})


@dataclass(frozen=True)
class SearchGrid:
    """The arrays a kernel searches: the grid padded by one blocked cell on every side.

    ``blocked`` is flat ``uint8`` of ``(height + 2) * (width + 2)``; ``cost`` is the flat
    ``float64`` per-cell step multiplier (≥ 1) of the same size, or an empty array when
    every step costs its length. Cell ``(x, y)`` is at index ``(y + 1) * stride + x + 1``.
    Derived arrays (move masks, connected regions, bitsets) are built on first use and
    kept; :attr:`nbytes` counts them.
    """

    blocked: np.ndarray
    cost: np.ndarray
    width: int
    height: int
    #: robot clearance (cells) the blocked array is inflated by, and the padded obstacles
    #: before inflation (exact segment clearance is checked against these)
    radius: float = 0.0
    obstacles: np.ndarray | None = None
    _derived: dict = field(default_factory=dict, repr=False, compare=False)
    #: called (no arguments) after a derived array was built (see :attr:`Grid.on_growth`)
    on_growth: Callable[[], None] | None = field(default=None, repr=False, compare=False)

    def _derive(self, key, build: Callable[[], Any]) -> Any:
        """The derived array(s) under ``key``, built by ``build()`` on first use."""
        v = self._derived.get(key)
        if v is None:
            v = self._derived[key] = build()
            if self.on_growth is not None:
                self.on_growth()
        return v

    def moves(self, connectivity: int, corner_cutting: bool) -> np.ndarray:
        """Flat ``uint8`` legal-move mask: bit ``d`` of cell ``i`` is set when the step from
        ``i`` in direction ``d`` is legal (target free; for a diagonal without corner
        cutting, both orthogonal neighbours free too). Built once per movement model."""
        key = (connectivity, bool(corner_cutting))
        return self._derive(key, lambda: self._build_moves(*key))

    def components(self, connectivity: int, corner_cutting: bool,
                   deadline: float = 0.0) -> np.ndarray:
        """Flat ``int32`` labels of the connected free regions under a movement model
        (0 = blocked): two cells have the same label exactly when a path joins them.
        Raises TIMEOUT when ``deadline`` passes before they are built."""
        def build():
            c, done = _label(self.moves(connectivity, corner_cutting), self.stride, deadline)
            if not done:
                raise spent("connected regions for goal_tolerance")
            return c
        return self._derive(("components", connectivity, bool(corner_cutting)), build)

    def bitsets(self) -> tuple[np.ndarray, np.ndarray]:
        """The blocked cells as bits, ``uint64 [line, word]``: rows (bit x of row y) and
        columns (bit y of column x), padded with blocked bits to whole words; for
        block-based jump scans."""
        def build():
            grid = self.blocked.reshape(self.height + 2, self.width + 2).astype(bool)
            return _pack_bits(grid), _pack_bits(grid.T)
        return self._derive("bitsets", build)

    def clearance_field(self) -> np.ndarray:
        """Flat ``uint8`` of the padded cells for exact segment clearance: bit 0 an
        obstacle (before inflation) beside a free cell, bit 1 a cell whose centre is closer
        than radius + √2/2 to an obstacle (:func:`.search.line_of_sight.visible_kernel`).
        Without a radius: the blocked cells."""
        if self.radius <= 0:
            return self.blocked

        def build():
            h, w = self.height + 2, self.width + 2
            raw = self.obstacles.reshape(h, w).astype(bool)
            near = inflate(raw, self.radius + MARGIN)
            # the nearest point of the obstacles to a free point lies on a box of an
            # obstacle with a free 4-neighbour: only those are tested exactly
            edge = raw.copy()
            edge[1:-1, 1:-1] &= ~(raw[:-2, 1:-1] & raw[2:, 1:-1] & raw[1:-1, :-2] & raw[1:-1, 2:])
            return (edge.astype(np.uint8) | (near.astype(np.uint8) << 1)).ravel()
        return self._derive("clearance_field", build)

    def clearance_edges(self) -> np.ndarray:
        """Bit 0 of :meth:`clearance_field` as ``uint64 [row, word]`` row bitsets (for the
        exact segment test); an empty array without a radius."""
        if self.radius <= 0:
            return NO_EDGES
        field = self.clearance_field()
        return self._derive("clearance_edges", lambda: _pack_bits(
            (field & 1).reshape(self.height + 2, self.width + 2).astype(bool)))

    def jump_table(self) -> np.ndarray:
        """The JPS+ jump table (``int16 [cell, direction]``, :mod:`.search.jump_table`),
        built on first use; an edit's search arrays start without one."""
        return self._derive("jump_table",
                            lambda: build_jump_table(self.blocked, self.width, self.height))

    def _build_moves(self, connectivity: int, corner_cutting: bool) -> np.ndarray:
        h, w = self.height + 2, self.width + 2
        free = self.blocked.reshape(h, w) == 0
        mask = np.zeros((h, w), np.uint8)
        inner = (slice(1, -1), slice(1, -1))
        for d in range(connectivity):
            dx, dy = int(DX[d]), int(DY[d])
            ok = free[1 + dy:h - 1 + dy, 1 + dx:w - 1 + dx].copy()
            if dx and dy and not corner_cutting:
                ok &= free[1:-1, 1 + dx:w - 1 + dx] & free[1 + dy:h - 1 + dy, 1:-1]
            mask[inner] |= ok.astype(np.uint8) << d
        mask[~free] = 0
        return mask.ravel()

    def patched(self, obstacles: np.ndarray, layer: np.ndarray | None,
                box: tuple[int, int, int, int],
                on_growth: Callable[[], None] | None) -> "SearchGrid":
        """These arrays for an edit of the grid they were built from whose cells changed
        only inside ``box`` (x0, y0, x1, y1): ``obstacles`` and the step-cost ``layer``
        (None: none) are the edited grid's (unpadded); copied, with the clearance, costs
        and move masks recomputed around the box; connected regions and bitsets are
        dropped (rebuilt on first use)."""
        x0, y0, x1, y1 = box
        h, w = self.height, self.width
        reach = int(math.ceil(self.radius + 0.5)) if self.radius > 0 else 0
        # A: cells whose clearance may change; B: the obstacles that decide it
        ax0, ay0 = max(0, x0 - reach), max(0, y0 - reach)
        ax1, ay1 = min(w - 1, x1 + reach), min(h - 1, y1 + reach)
        bx0, by0 = max(0, ax0 - reach), max(0, ay0 - reach)
        bx1, by1 = min(w - 1, ax1 + reach), min(h - 1, ay1 + reach)
        sub = obstacles[by0:by1 + 1, bx0:bx1 + 1]
        inflated = inflate(sub, self.radius) if self.radius > 0 else sub
        padded = self.blocked.reshape(h + 2, w + 2).copy()
        padded[ay0 + 1:ay1 + 2, ax0 + 1:ax1 + 2] = \
            inflated[ay0 - by0:ay1 - by0 + 1, ax0 - bx0:ax1 - bx0 + 1]
        raw = None
        if self.radius > 0:
            raw = self.obstacles.reshape(h + 2, w + 2).copy()
            raw[y0 + 1:y1 + 2, x0 + 1:x1 + 2] = obstacles[y0:y1 + 1, x0:x1 + 1]
            raw = raw.ravel()
        cost = self.cost
        if layer is None:
            cost = np.empty(0, dtype=np.float64)
        else:
            pc = (np.ones((h + 2, w + 2)) if self.cost.size == 0
                  else self.cost.reshape(h + 2, w + 2).copy())
            if self.cost.size == 0:
                pc[1:-1, 1:-1] = layer
            else:
                pc[y0 + 1:y1 + 2, x0 + 1:x1 + 2] = layer[y0:y1 + 1, x0:x1 + 1]
            cost = pc.ravel()
        blocked = padded.ravel()
        out = SearchGrid(blocked, cost, w, h, self.radius, blocked if raw is None else raw,
                         on_growth=on_growth)
        # move masks change where a cell or one of its neighbours changed: A grown by one
        cx0, cy0, cx1, cy1 = max(0, ax0 - 1), max(0, ay0 - 1), min(w - 1, ax1 + 1), \
            min(h - 1, ay1 + 1)
        # a snapshot: planner threads may add derived arrays meanwhile
        for key, mask in list(self._derived.items()):
            if not (isinstance(key, tuple) and len(key) == 2):
                continue
            fresh = out._window_moves(key[0], key[1], cx0, cy0, cx1, cy1)
            m = mask.reshape(h + 2, w + 2).copy()
            m[cy0 + 1:cy1 + 2, cx0 + 1:cx1 + 2] = fresh
            out._derived[key] = m.ravel()
        return out

    def _window_moves(self, connectivity: int, corner_cutting: bool, x0: int, y0: int,
                      x1: int, y1: int) -> np.ndarray:
        """The move masks of cells ``x0..x1, y0..y1`` (as :meth:`_build_moves` makes them)."""
        full_w = self.width + 2
        free = self.blocked.reshape(self.height + 2, full_w) == 0
        # padded coordinates of the window, with one cell of neighbours around it
        py0, py1, px0, px1 = y0 + 1, y1 + 2, x0 + 1, x1 + 2
        mask = np.zeros((py1 - py0, px1 - px0), np.uint8)
        for d in range(connectivity):
            dx, dy = int(DX[d]), int(DY[d])
            ok = free[py0 + dy:py1 + dy, px0 + dx:px1 + dx].copy()
            if dx and dy and not corner_cutting:
                ok &= free[py0:py1, px0 + dx:px1 + dx] & free[py0 + dy:py1 + dy, px0:px1]
            mask |= ok.astype(np.uint8) << d
        mask[~free[py0:py1, px0:px1]] = 0
        return mask

    @property
    def stride(self) -> int:
        return self.width + 2

    def index(self, x: int, y: int) -> int:
        return (y + 1) * (self.width + 2) + x + 1

    def min_cost(self) -> float:
        """The smallest step multiplier, which keeps scaled heuristics admissible."""
        return float(self.cost.min()) if self.cost.size else 1.0

    @property
    def nbytes(self) -> int:
        """Bytes held by these arrays and everything derived from them so far."""
        arrays = [self.blocked, self.cost]
        if self.obstacles is not None and self.obstacles is not self.blocked:
            arrays.append(self.obstacles)
        for v in list(self._derived.values()):
            arrays.extend(v if isinstance(v, tuple) else (v,))
        return sum(a.nbytes for a in arrays)


NO_EDGES = np.zeros((0, 1), np.uint64)
#: a point of a cell is at most this far from the cell's centre (cells)
MARGIN = math.sqrt(0.5) + 1e-9
