"""Independent oracles for fleet plans: an exact joint-space search (tiny instances) and a
simulation of robots that run late or early following the dependency graph. Neither uses
the library's solvers."""
from __future__ import annotations

import heapq
import itertools
import random

import numpy as np

MOVES = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))


def optimal_soc(blocked: np.ndarray, starts, goals) -> int | None:
    """Least sum of costs by Dijkstra over joint states (positions, robots finished), under
    the no-vertex, no-swap, no-rotation rules; None when unsolvable. Only for 2-3 robots on
    small grids."""
    h, w = blocked.shape
    n = len(starts)
    goals = [tuple(g) for g in goals]
    pos0 = tuple(tuple(s) for s in starts)
    home = [i for i in range(n) if pos0[i] == goals[i]]
    best = {}
    for k in range(len(home) + 1):       # robots starting on their goal may be done at 0
        for fin in itertools.combinations(home, k):
            best[(pos0, sum(1 << i for i in fin))] = 0
    heap = [(0, s) for s in best]
    full = (1 << n) - 1
    while heap:
        cost, state = heapq.heappop(heap)
        if best.get(state) != cost:
            continue
        pos, done = state
        if done == full:
            return cost
        choices = []
        for i, p in enumerate(pos):
            if done >> i & 1:
                choices.append([p])
                continue
            opts = []
            for dx, dy in MOVES:
                x, y = p[0] + dx, p[1] + dy
                if 0 <= x < w and 0 <= y < h and not blocked[y, x]:
                    opts.append((x, y))
            choices.append(opts)
        step = n - (done).bit_count()
        for nxt in itertools.product(*choices):
            if len(set(nxt)) < n:
                continue
            moving = {pos[i]: nxt[i] for i in range(n) if nxt[i] != pos[i]}
            if any(moving.get(nxt[i]) == pos[i] for i in range(n) if nxt[i] != pos[i]):
                continue  # swap
            if _rotates(moving):
                continue
            # robots standing on their goal may finish here for good (or go on)
            free = [i for i in range(n) if not done >> i & 1 and nxt[i] == goals[i]]
            for k in range(len(free) + 1):
                for fin in itertools.combinations(free, k):
                    nd = done
                    for i in fin:
                        nd |= 1 << i
                    s2 = (nxt, nd)
                    c2 = cost + step
                    if c2 < best.get(s2, 1 << 60):
                        best[s2] = c2
                        heapq.heappush(heap, (c2, s2))
    return None


def _rotates(moving: dict) -> bool:
    for a in moving:
        seen = {a}
        b = moving[a]
        while b in moving:
            if b == a:
                return len(seen) > 2
            if b in seen:
                break
            seen.add(b)
            b = moving[b]
    return False


def simulate(paths_cells, waypoints, depends_on, rng: random.Random) -> tuple[bool, str]:
    """Run robots in a random interleaving of asynchronous events: a robot at waypoint
    ``k`` whose waypoint ``k + 1`` dependencies are all reached starts moving; each move
    first holds both cells, then releases the old one. Returns ``(ok, why)``: a collision
    or a deadlock is a failure."""
    n = len(paths_cells)
    runs = []
    for i in range(n):
        steps = [int(t) for t in waypoints[i][:, 1]]
        cells = [tuple(c) for c in paths_cells[i]]
        segs = []
        for k in range(1, len(steps)):
            seg = []
            for t in range(steps[k - 1] + 1, steps[k] + 1):
                if cells[t] != (seg[-1] if seg else cells[steps[k - 1]]):
                    seg.append(cells[t])
            segs.append(seg)
        runs.append(segs)
    reached = [0] * n
    cursor = [0] * n            # cells of the current segment entered
    moving = [None] * n         # (from, to) while a move is under way
    where = [tuple(paths_cells[i][0]) for i in range(n)]
    held = {}
    for i in range(n):
        if where[i] in held:
            return False, f"robots {held[where[i]]} and {i} start on one cell"
        held[where[i]] = i
    while True:
        ready = []
        for i in range(n):
            if moving[i] is not None:
                ready.append(i)
            elif reached[i] < len(runs[i]):
                k = reached[i] + 1
                if cursor[i] > 0 or all(reached[j] >= m for j, m in depends_on[i][k]):
                    ready.append(i)
        if not ready:
            if all(reached[i] == len(runs[i]) for i in range(n)):
                return True, ""
            return False, f"deadlock: reached {reached}"
        i = rng.choice(ready)
        if moving[i] is not None:          # finish the move: release the old cell
            old, new = moving[i]
            del held[old]
            where[i] = new
            moving[i] = None
            cursor[i] += 1
            if cursor[i] == len(runs[i][reached[i]]):
                reached[i] += 1
                cursor[i] = 0
            continue
        target = runs[i][reached[i]][cursor[i]]
        if target in held:
            return False, f"collision: robot {i} enters {target} held by {held[target]}"
        held[target] = i
        moving[i] = (where[i], target)
