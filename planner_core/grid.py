"""The occupancy grid: what is blocked, what is unknown, what costs more, and where it is.

Cells are addressed ``(x, y)``: ``x`` the column from the left, ``y`` the row from the top,
both 0-based. Arrays are indexed ``[row, col]`` = ``[y, x]``.
"""
from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numba import njit

from . import budget, compiled
from .clearance import inflate
from .errors import InvalidMap
from .search.jump_table import build as build_jump_table
from .search.workspace import pool
from .search.moves import DX, DY, TIMED_OUT, now

#: the accepted map frame: metres per cell, and the largest |origin| coordinate (m); with
#: at most 2^31 cells a side, every world coordinate a map yields stays finite
MIN_RESOLUTION, MAX_RESOLUTION = 1e-6, 1e4
MAX_ORIGIN = 1e9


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


def _spent(stage: str) -> Exception:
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
                raise _spent("connected regions for goal_tolerance")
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

    def patched(self, grid: "Grid", allow_unknown: bool, unknown_cost: float,
                box: tuple[int, int, int, int]) -> "SearchGrid":
        """These arrays for ``grid``, an edit of the grid they were built from whose cells
        changed only inside ``box`` (x0, y0, x1, y1): copied, with the clearance, costs and
        move masks recomputed around the box; connected regions and bitsets are dropped
        (rebuilt on first use)."""
        x0, y0, x1, y1 = box
        h, w = self.height, self.width
        reach = int(math.ceil(self.radius + 0.5)) if self.radius > 0 else 0
        # A: cells whose clearance may change; B: the obstacles that decide it
        ax0, ay0 = max(0, x0 - reach), max(0, y0 - reach)
        ax1, ay1 = min(w - 1, x1 + reach), min(h - 1, y1 + reach)
        bx0, by0 = max(0, ax0 - reach), max(0, ay0 - reach)
        bx1, by1 = min(w - 1, ax1 + reach), min(h - 1, ay1 + reach)
        obstacles = grid.impassable(allow_unknown)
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
        layer = grid.step_costs(allow_unknown, unknown_cost)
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
                         on_growth=grid._grown)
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
#: the largest map (padded cells) whose JPS+ table :meth:`Grid.prepare` builds (64 MB)
PREPARED_TABLE_CELLS = 1 << 22
#: option sets (unknown space, clearance) whose search arrays a Grid keeps, newest first
SEARCH_GRIDS_PER_MAP = 4


class Grid:
    """A 2-D occupancy grid.

    Parameters
    ----------
    blocked : 2-D bool array ``[row, col]``, True = obstacle.
    unknown : optional 2-D bool array, True = unknown space (ROS ``-1``); planned as blocked
        unless a request says ``allow_unknown``.
    cost : optional 2-D float array of step-cost multipliers ≥ 1 (1 = free space). A step
        between two cells costs its length times the mean of their multipliers.
    resolution : metres per cell (1e-6 to 1e4), or None when the map has no scale.
    origin : world position ``(x, y)`` in metres of the lower-left corner of the map (ROS);
        each coordinate within ±1e9.
    yaw : the map's rotation in the world (radians, counter-clockwise; ROS ``origin``'s
        third value): a cell's world position is ``origin + R(yaw) · (its offset from the
        lower-left corner)``.
    """

    def __init__(self, blocked, *, unknown=None, cost=None, resolution: float | None = None,
                 origin: tuple[float, float] = (0.0, 0.0), yaw: float = 0.0):
        blocked = np.asarray(blocked)
        if blocked.ndim != 2 or blocked.shape[0] == 0 or blocked.shape[1] == 0:
            raise InvalidMap("a map must be a non-empty 2-D array",
                             {"shape": list(blocked.shape)})
        self.blocked = np.ascontiguousarray(blocked, dtype=bool)
        self.unknown = None if unknown is None else self._layer(unknown, bool, "unknown")
        self.cost = None
        if cost is not None:
            c = self._layer(cost, np.float64, "cost")
            if not np.all(np.isfinite(c)) or c.min() < 1.0:
                raise InvalidMap("cost multipliers must be finite and >= 1",
                                 {"min": float(np.nanmin(c))})
            self.cost = c
        self.resolution = None if resolution is None else _resolution(resolution)
        self.origin = _origin(origin)
        self.yaw = _yaw(yaw)
        self._cache: OrderedDict[tuple, SearchGrid] = OrderedDict()
        self._lock = threading.Lock()
        #: called (no arguments) after new search arrays were built: a cache that holds
        #: this grid to a byte budget re-counts it then
        self.on_growth: Callable[[], None] | None = None

    def edited(self, blocked: np.ndarray, unknown: np.ndarray | None,
               cost: np.ndarray | None, box: tuple[int, int, int, int] | None) -> "Grid":
        """A new grid with these layers, which differ from this grid's only inside ``box``
        (x0, y0, x1, y1; None: nowhere); its search arrays are this grid's, patched
        around the box instead of rebuilt."""
        g = Grid(blocked, unknown=unknown, cost=cost, resolution=self.resolution,
                 origin=self.origin, yaw=self.yaw)
        with self._lock:
            cached = list(self._cache.items())
        for key, sg in cached:
            g._cache[key] = sg if box is None else sg.patched(g, key[0], key[1], box)
        return g

    def with_frame(self, *, resolution: float | None = None,
                   origin: tuple[float, float] | None = None,
                   yaw: float | None = None) -> "Grid":
        """The same layers in another world frame (what is not given is kept)."""
        return Grid(self.blocked, unknown=self.unknown, cost=self.cost,
                    resolution=self.resolution if resolution is None else resolution,
                    origin=self.origin if origin is None else origin,
                    yaw=self.yaw if yaw is None else yaw)

    def _layer(self, a, dtype, name: str) -> np.ndarray:
        a = np.asarray(a, dtype=dtype)
        if a.shape != self.blocked.shape:
            raise InvalidMap(f"{name} layer shape differs from the map",
                             {"map": list(self.blocked.shape), name: list(a.shape)})
        return np.ascontiguousarray(a)

    @property
    def height(self) -> int:
        return self.blocked.shape[0]

    @property
    def width(self) -> int:
        return self.blocked.shape[1]

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape

    def contains(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def impassable(self, allow_unknown: bool = False) -> np.ndarray:
        """Bool ``[row, col]`` mask of the cells no path may enter."""
        if self.unknown is None or allow_unknown:
            return self.blocked
        return self.blocked | self.unknown

    def step_costs(self, allow_unknown: bool, unknown_cost: float) -> np.ndarray | None:
        """The step-cost multipliers ``[row, col]`` a search uses: the cost layer, with
        unknown cells at least ``unknown_cost`` when they are allowed; None when every
        step costs its length."""
        cost = self.cost
        if allow_unknown and self.unknown is not None and unknown_cost != 1.0:
            cost = np.ones(self.shape) if cost is None else cost.copy()
            cost[self.unknown] = np.maximum(cost[self.unknown], unknown_cost)
        return cost

    def search_grid(self, allow_unknown: bool = False, unknown_cost: float = 1.0,
                    inflation_radius: float = 0.0, deadline: float = 0.0) -> SearchGrid:
        """The padded kernel arrays for these options (unknown space, robot clearance in
        cells), built once per grid and option set; TIMEOUT when building them would run
        past ``deadline`` (a perf_counter value, 0 = none)."""
        key = (bool(allow_unknown), float(unknown_cost) if allow_unknown else 1.0,
               float(inflation_radius))
        with self._lock:
            sg = self._cache.get(key)
            if sg is not None:
                self._cache.move_to_end(key)
                return sg
        sg = self._build_search_grid(*key, deadline)   # outside the lock: may take a while
        with self._lock:
            sg = self._cache.setdefault(key, sg)
            while len(self._cache) > SEARCH_GRIDS_PER_MAP:
                self._cache.popitem(last=False)
        self._grown()
        return sg

    def _grown(self) -> None:
        if self.on_growth is not None:
            self.on_growth()

    def prepare(self) -> None:
        """Build what a plan with the default options reads, so the first one does not pay
        for it: the search arrays, the 8-connected move mask, the jump scans' bitsets,
        without a cost layer the JPS+ jump table (16 bytes a cell: up to
        PREPARED_TABLE_CELLS cells; a larger map builds it when jps_plus first plans), and
        an idle search workspace of the map's size. The jump table waits for its kernel to
        be compiled (:mod:`.compiled`): preparing never compiles."""
        sg = self.search_grid()
        pool().reserve(sg.blocked.shape[0])
        sg.moves(8, False)
        sg.bitsets()
        if sg.cost.size == 0 and sg.blocked.size <= PREPARED_TABLE_CELLS and \
                compiled.ready("jump_table"):
            sg.jump_table()

    def _build_search_grid(self, allow_unknown: bool, unknown_cost: float, radius: float,
                           deadline: float) -> SearchGrid:
        h, w = self.shape
        padded = np.ones((h + 2, w + 2), dtype=np.uint8)
        obstacles = self.impassable(allow_unknown)
        inflated = inflate(obstacles, radius, deadline)
        if inflated is None:
            raise _spent("robot clearance (inflation)")
        padded[1:-1, 1:-1] = inflated
        raw = None
        if radius > 0:
            raw = np.zeros((h + 2, w + 2), dtype=np.uint8)
            raw[1:-1, 1:-1] = obstacles
            raw = raw.ravel()
        cost = self.step_costs(allow_unknown, unknown_cost)
        if cost is None:
            flat_cost = np.empty(0, dtype=np.float64)
        else:
            pc = np.ones((h + 2, w + 2), dtype=np.float64)
            pc[1:-1, 1:-1] = cost
            flat_cost = pc.ravel()
        blocked = padded.ravel()
        return SearchGrid(blocked, flat_cost, w, h, float(radius),
                          blocked if raw is None else raw, on_growth=self._grown)

    def trim_search_grids(self, keep: int) -> None:
        """Drop all but the ``keep`` most recently used sets of search arrays."""
        with self._lock:
            while len(self._cache) > keep:
                self._cache.popitem(last=False)

    @property
    def nbytes(self) -> int:
        """Bytes held by the map's layers and its cached search arrays."""
        layers = [self.blocked, self.unknown, self.cost]
        with self._lock:
            grids = list(self._cache.values())
        return sum(a.nbytes for a in layers if a is not None) + sum(g.nbytes for g in grids)

    def to_world(self, px, py):
        """World coordinates (m, ROS map frame) of positions in cells measured from the
        map's top-left corner (``px`` right, ``py`` down; a cell's centre is ``x + 0.5,
        y + 0.5``); scalars or arrays. The ROS map_server transform: ``origin +
        R(yaw) · (px, height - py) · resolution``."""
        if self.resolution is None:
            raise ValueError("the map has no resolution")
        r = self.resolution
        lx = np.asarray(px, dtype=np.float64) * r
        ly = (self.height - np.asarray(py, dtype=np.float64)) * r
        if self.yaw == 0.0:
            return self.origin[0] + lx, self.origin[1] + ly
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.origin[0] + c * lx - s * ly, self.origin[1] + s * lx + c * ly

    def from_world(self, wx, wy):
        """The inverse of :meth:`to_world`: positions in cells from the top-left corner."""
        if self.resolution is None:
            raise ValueError("the map has no resolution")
        dx = np.asarray(wx, dtype=np.float64) - self.origin[0]
        dy = np.asarray(wy, dtype=np.float64) - self.origin[1]
        if self.yaw != 0.0:
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            dx, dy = c * dx + s * dy, -s * dx + c * dy
        return dx / self.resolution, self.height - dy / self.resolution

    def cell_to_world(self, x: float, y: float) -> tuple[float, float]:
        """World coordinates (m) of a cell centre."""
        wx, wy = self.to_world(x + 0.5, y + 0.5)
        return float(wx), float(wy)

    def __repr__(self) -> str:
        return f"Grid({self.width}x{self.height}, blocked={int(self.blocked.sum())})"


def _resolution(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or \
            not (MIN_RESOLUTION <= float(v) <= MAX_RESOLUTION):
        raise InvalidMap(f"resolution must be a number of m/cell in [{MIN_RESOLUTION:g}, "
                         f"{MAX_RESOLUTION:g}]", {"resolution": repr(v)[:40]})
    return float(v)


def _yaw(v) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InvalidMap("the origin's yaw must be a number (radians)",
                         {"yaw": repr(v)[:40]}) from None
    if not math.isfinite(v) or abs(v) > 100.0:
        raise InvalidMap("the origin's yaw must be finite radians (|yaw| <= 100)",
                         {"yaw": repr(v)[:40]})
    return math.remainder(v, 2 * math.pi) if abs(v) > math.pi else v


def _origin(o) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in o)
    except (TypeError, ValueError):
        raise InvalidMap("origin must be (x, y) in metres", {"origin": repr(o)[:80]}) from None
    if not all(math.isfinite(v) and abs(v) <= MAX_ORIGIN for v in (x, y)):
        raise InvalidMap(f"origin coordinates must be finite and within ±{MAX_ORIGIN:g} m",
                         {"origin": [repr(x)[:40], repr(y)[:40]]})
    return x, y
