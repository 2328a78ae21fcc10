"""The occupancy grid: what is blocked, what is unknown, what costs more, and where it is
(its frame); and the search arrays of each option set (:mod:`.search_grid`), kept per map.

Cells are addressed ``(x, y)``: ``x`` the column from the left, ``y`` the row from the top,
both 0-based. Arrays are indexed ``[row, col]`` = ``[y, x]``.
"""
from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict
from typing import Callable, Protocol

import numpy as np

from . import compiled, numbers
from .clearance import inflate
from .errors import InvalidMap
from .search.workspace import pool
from .search_grid import SearchGrid, spent

#: the accepted map frame: metres per cell, and the largest |origin| coordinate (m); with
#: at most 2^31 cells a side, every world coordinate a map yields stays finite
MIN_RESOLUTION, MAX_RESOLUTION = 1e-6, 1e4
MAX_ORIGIN = 1e9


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
            g._cache[key] = sg if box is None else sg.patched(
                g.impassable(key[0]), g.step_costs(key[0], key[1]), box, g._growth_signal())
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

    def _growth_signal(self) -> Callable[[], None]:
        """What a search grid of this grid calls when it grew: this grid's ``_grown``,
        through a weak reference (a strong one would make the two a cycle, freed only by
        the garbage collector's rare full passes: an evicted map's arrays stayed)."""
        ref = weakref.ref(self)

        def grown() -> None:
            g = ref()
            if g is not None:
                g._grown()
        return grown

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
            raise spent("robot clearance (inflation)")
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
                          blocked if raw is None else raw, on_growth=self._growth_signal())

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


def _frame_refused(field: str, value, reason: str) -> InvalidMap:
    return InvalidMap(f"{field} {reason}", {"field": field, "value": numbers.shown(value),
                                            "reason": reason})


def _resolution(v) -> float:
    """Metres per cell, in [MIN_RESOLUTION, MAX_RESOLUTION]."""
    return numbers.number(v, "resolution", minimum=MIN_RESOLUTION, maximum=MAX_RESOLUTION,
                          refuse=_frame_refused)


def _yaw(v) -> float:
    """The origin's yaw (radians, |yaw| <= 100), within [-pi, pi]."""
    v = numbers.number(v, "origin.yaw", minimum=-100.0, maximum=100.0, refuse=_frame_refused)
    return math.remainder(v, 2 * math.pi) if abs(v) > math.pi else v


def _origin(o) -> tuple[float, float]:
    """The origin's (x, y), metres within ±MAX_ORIGIN."""
    try:
        x, y = o
    except (TypeError, ValueError):
        raise InvalidMap("origin must be (x, y) in metres", {"origin": repr(o)[:80]}) from None
    return tuple(numbers.number(v, f"origin.{k}", minimum=-MAX_ORIGIN, maximum=MAX_ORIGIN,
                                refuse=_frame_refused) for v, k in ((x, "x"), (y, "y")))


class MapSource(Protocol):
    """Where a session's map comes from: ``resolve(ref)`` gives the grid and its version
    label (a map store, or :class:`OneMap`)."""
    def resolve(self, ref: str) -> tuple[Grid, str]: ...


class OneMap:
    """A :class:`MapSource` of one grid (a library session on a map that never changes)."""

    def __init__(self, grid: Grid, label: str = "map"):
        self.grid, self.label = grid, label

    def resolve(self, ref: str) -> tuple[Grid, str]:
        return self.grid, self.label
