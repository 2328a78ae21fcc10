"""What a fleet's robots are observed as, step after step: a cell or a pose and a heading
(:class:`Observation`), read into cells and headings, and checked that they can all be
true (OBSERVATION_CONFLICT names the robots otherwise)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import ObservationConflict
from ..frames import MAX_CELL, check_theta, to_cell
from ..grid import Grid
from ..numbers import all_whole


@dataclass
class Observation:
    """A robot's observed state: a ``cell`` (``{"x", "y"}``) or a ``pose`` (metres and
    radians in the map frame, ``{"x", "y", "theta"}``), and a heading (None: from the
    pose's theta, else kept)."""
    id: str
    cell: dict | None = None
    pose: dict | None = None
    heading: int | None = None


def heading_of(theta: float) -> int:
    """The heading (0 east, 1 south, 2 west, 3 north) nearest an angle (radians,
    counter-clockwise from the map's +x column axis: a map-frame angle less the map's
    yaw)."""
    return int(-round(theta / (np.pi / 2))) % 4


def observed_states(grid: Grid, robots: Sequence[Observation]) -> tuple[np.ndarray,
                                                                        np.ndarray]:
    """Robots' cells ``(n, 2)`` and headings from their cells or poses (-1: a robot that
    gave neither a heading nor a pose's theta). Cells are read at once when every robot
    gives whole cell numbers; poses (and anything else) go through :func:`to_cell`."""
    n = len(robots)
    heads = np.array([-1 if r.heading is None else r.heading for r in robots], np.int64)
    if all(r.cell is not None for r in robots):
        xy = np.array([(r.cell["x"], r.cell["y"]) for r in robots], np.float64).reshape(n, 2)
        if all_whole(xy, MAX_CELL):
            return xy.astype(np.int64), heads
    cells = np.empty((n, 2), np.int64)
    for k, r in enumerate(robots):
        point, frame = (r.cell, "cell") if r.cell is not None else (r.pose, "map")
        (x, y), _ = to_cell(grid, point["x"], point["y"], frame, f"robots[{r.id}]")
        cells[k] = (x, y)
        theta = None if r.pose is None else check_theta(r.pose.get("theta"),
                                                        f"robots[{r.id}].pose")
        if r.heading is None and theta is not None:
            heads[k] = heading_of(theta - grid.yaw)
    return cells, heads


def check_observations(blocked: np.ndarray, ids: list[str], prev: list[list[int]],
                       prev_heads: list[int], cells: np.ndarray, heads: np.ndarray,
                       rotation: bool) -> None:
    """OBSERVATION_CONFLICT naming the robots when states cannot all be true: a robot off
    the free cells, two on one cell, or a jump (more than one cell, or a half turn, since
    the last step)."""
    h, w = blocked.shape
    x, y = cells[:, 0], cells[:, 1]
    inside = (x >= 0) & (y >= 0) & (x < w) & (y < h)
    off = ~inside
    off[inside] = blocked[y[inside], x[inside]]
    if off.any():
        bad = [ids[i] for i in np.flatnonzero(off)[:20]]
        raise ObservationConflict(f"robot(s) {', '.join(bad)} observed off the free cells",
                                  {"robots": bad, "reason": "blocked"})
    flat = y * w + x
    order = np.argsort(flat, kind="stable")
    same = np.flatnonzero(flat[order][1:] == flat[order][:-1])
    if len(same):
        a, b = ids[order[same[0]]], ids[order[same[0] + 1]]
        raise ObservationConflict(f"robots {a} and {b} observed on one cell",
                                  {"robots": [a, b], "reason": "shared_cell",
                                   "cell": {"x": int(x[order[same[0]]]),
                                            "y": int(y[order[same[0]]])}})
    before = np.asarray(prev, np.int64).reshape(-1, 2)
    jump = np.abs(cells - before).sum(axis=1) > 1
    if rotation:
        jump |= (np.asarray(heads) - np.asarray(prev_heads)) % 4 == 2
    if jump.any():
        bad = [ids[i] for i in np.flatnonzero(jump)[:20]]
        raise ObservationConflict(f"robot(s) {', '.join(bad)} moved further than one step "
                                  "allows since the last step", {"robots": bad,
                                                                 "reason": "jump"})
