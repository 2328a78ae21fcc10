"""An independent checker of fleet plans: it shares no code with the solvers (plain Python
and numpy over cells), so tests can hold every solver to the rules.

Rules (MovingAI MAPF): every step a robot stays or moves to a free 4-neighbour inside the
map; no two robots on one cell at one step (an arrived robot parks on its goal for good);
no two swap cells in one step; and, unless ``rotations`` is True, no cycle of robots
moves each into the cell another leaves. With ``headings`` (the rotation model, MAPF_T)
each step is instead a move forward one cell in the robot's heading (0 east, 1 south,
2 west, 3 north), a quarter turn, or a wait. Metrics are computed here too, the lower
bound by scipy's shortest paths.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

Cell = tuple[int, int]


@dataclass
class FleetReport:
    valid: bool
    errors: list[str] = field(default_factory=list)
    sum_of_costs: int = 0
    sum_of_loss: int = 0
    makespan: int = 0
    lower_bound: int = 0


def _distances(blocked: np.ndarray, starts: Sequence[Cell], goals: Sequence[Cell],
               chunk: int = 256) -> list[int | None]:
    """Each robot's shortest distance on 4 neighbours (None: none), by scipy's
    breadth-first shortest paths from the goals, ``chunk`` goals at a time (scipy is
    imported here: the core imports without it, as its layer test checks)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path
    h, w = blocked.shape
    free = ~blocked.ravel()
    ids = np.full(h * w, -1, np.int64)
    ids[free] = np.arange(int(free.sum()))
    src, dst = [], []
    for dx, dy in ((1, 0), (0, 1)):
        a = np.zeros((h, w), bool)
        a[:h - dy, :w - dx] = ~blocked[:h - dy, :w - dx] & ~blocked[dy:, dx:]
        y, x = np.nonzero(a)
        src.append(ids[y * w + x])
        dst.append(ids[(y + dy) * w + x + dx])
    src, dst = np.concatenate(src), np.concatenate(dst)
    m = int(free.sum())
    graph = csr_matrix((np.ones(len(src)), (src, dst)), shape=(m, m))
    at = np.array([ids[y * w + x] for x, y in starts], np.int64)
    to = np.array([ids[y * w + x] for x, y in goals], np.int64)
    out: list[int | None] = [None] * len(starts)
    for k in range(0, len(to), chunk):
        rows = shortest_path(graph, directed=False, unweighted=True, indices=to[k:k + chunk])
        for r, i in enumerate(range(k, min(k + chunk, len(to)))):
            d = rows[r, at[i]]
            out[i] = int(d) if np.isfinite(d) else None
    return out


#: (dx, dy) of a step forward per heading
AHEAD = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}


def _check_turns(i: int, p: list[Cell], hs: list[int], start: int | None, bad) -> None:
    """Robot ``i``'s steps by the rotation model: forward in its heading, a quarter turn in
    place, or a wait."""
    if len(hs) != len(p):
        bad(f"robot {i}: {len(hs)} headings for {len(p)} steps")
        return
    if start is not None and hs and hs[0] != start:
        bad(f"robot {i}: starts heading {hs[0]}, not {start}")
    for t in range(1, len(p)):
        (x0, y0), (x1, y1), h0, h1 = p[t - 1], p[t], hs[t - 1], hs[t]
        if h1 not in AHEAD:
            bad(f"robot {i}: heading {h1} at step {t}")
        elif (x0, y0) != (x1, y1):
            if (x1 - x0, y1 - y0) != AHEAD.get(h0) or h1 != h0:
                bad(f"robot {i}: moves {(x0, y0)} -> {(x1, y1)} heading {h0} -> {h1} at "
                    f"step {t}, not forward")
        elif (h1 - h0) % 4 == 2:
            bad(f"robot {i}: turns half round at step {t}")


def validate_fleet(blocked: np.ndarray, starts: Sequence[Cell], goals: Sequence[Cell],
                   paths: Sequence[Sequence[Cell]], *, rotations: bool = False,
                   headings: Sequence[Sequence[int]] | None = None,
                   start_headings: Sequence[int] | None = None,
                   max_errors: int = 20) -> FleetReport:
    """Check ``paths`` (per robot, its cell ``(x, y)`` at steps 0, 1, ... up to its
    arrival) on the grid ``blocked`` (bool ``[row, col]``); with ``headings`` (per robot,
    its heading at each of those steps) by the rotation model, from ``start_headings``
    when given."""
    errors: list[str] = []

    def bad(msg: str) -> None:
        if len(errors) < max_errors:
            errors.append(msg)

    h, w = blocked.shape
    n = len(paths)
    if not (len(starts) == len(goals) == n):
        return FleetReport(False, ["starts, goals and paths differ in number"])
    paths = [[(int(x), int(y)) for x, y in p] for p in paths]
    for i, p in enumerate(paths):
        if not p:
            bad(f"robot {i}: empty path")
            continue
        if p[0] != tuple(starts[i]):
            bad(f"robot {i}: starts at {p[0]}, not {tuple(starts[i])}")
        if p[-1] != tuple(goals[i]):
            bad(f"robot {i}: ends at {p[-1]}, not its goal {tuple(goals[i])}")
        for t, (x, y) in enumerate(p):
            if not (0 <= x < w and 0 <= y < h) or blocked[y, x]:
                bad(f"robot {i}: step {t} at {(x, y)}, outside or blocked")
            if t and abs(x - p[t - 1][0]) + abs(y - p[t - 1][1]) > 1:
                bad(f"robot {i}: jump {p[t - 1]} -> {(x, y)} at step {t}")
    if headings is not None:
        for i, p in enumerate(paths):
            _check_turns(i, p, [int(h) for h in headings[i]],
                         None if start_headings is None else int(start_headings[i]), bad)
    if errors:
        return FleetReport(False, errors)
    horizon = max(len(p) for p in paths)

    def at(i: int, t: int) -> Cell:
        p = paths[i]
        return p[t] if t < len(p) else p[-1]

    for t in range(horizon + 1):
        here = {}
        for i in range(n):
            c = at(i, t)
            if c in here:
                bad(f"vertex conflict: robots {here[c]} and {i} on {c} at step {t}")
            here[c] = i
        if t == horizon:
            break
        nxt = {i: at(i, t + 1) for i in range(n)}
        for i in range(n):
            j = here.get(nxt[i])
            if j is not None and j != i and nxt[j] == at(i, t) and i < j:
                bad(f"swap conflict: robots {i} and {j} between steps {t} and {t + 1}")
        if not rotations:
            state: dict[int, int] = {}           # robot -> 1 on this walk, 2 walked
            for s in range(n):
                walk: list[int] = []
                i, closed = s, False
                while True:
                    if i in state:
                        closed = state[i] == 1       # the walk came back to itself
                        break
                    if nxt[i] == at(i, t):
                        break
                    state[i] = 1
                    walk.append(i)
                    j = here.get(nxt[i])
                    if j is None:
                        break
                    i = j
                if closed and len(walk) - walk.index(i) > 2:
                    bad(f"rotation: robots {sorted(walk[walk.index(i):])} rotate at step {t}")
                for k in walk:
                    state[k] = 2
    soc = loss = 0
    for i, p in enumerate(paths):
        soc += len(p) - 1
        g = tuple(goals[i])
        loss += sum(1 for t in range(len(p) - 1) if not (p[t] == g and p[t + 1] == g))
    lb = 0
    for i, d in enumerate(_distances(blocked, starts, goals)):
        if d is None:
            bad(f"robot {i}: its goal is unreachable")
        else:
            lb += d
    return FleetReport(not errors, errors, soc, loss, max(len(p) - 1 for p in paths), lb)
