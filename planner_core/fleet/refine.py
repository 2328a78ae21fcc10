"""Anytime refinement by large neighbourhood search (MAPF-LNS, Li et al., IJCAI-21), and
prioritized planning, both on space-time A* (:mod:`.spacetime`), compiled.

LNS repeatedly takes a few robots out of a solution (a neighbourhood), plans them again one
by one among the others in random order, and keeps the new paths when their sum of loss is
no larger. Neighbourhoods come from three rules, picked adaptively by the improvement each
brought (ALNS): random robots; the most delayed robot and the robots met on random walks
around its path; the robots passing near a random intersection.

Prioritized planning plans robots one by one (longest first, then random orders until the
deadline) among those already planned; it is incomplete and fails when a robot finds no
path.

Paths are ``int32 [robot, step]`` arrays with each robot's ``arrival`` (it stays on its
goal after it); memory is linear in robots x makespan.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.moves import now
from .rng import rand
from .spacetime import (
    FULL,
    LOSS,
    at,
    enrol,
    last_visit,
    no_constraints,
    occupancy,
    plan,
    rebuilt,
    room,
    scratch,
    withdraw,
)

#: largest cost a search accepts when unbounded (beyond any distance table entry)
UNBOUNDED = 2 ** 30 - 1


@njit(cache=True)
def path_loss(path, arrival, goal):
    """Steps of ``path[0..arrival]`` that are not waits on the goal."""
    loss = 0
    for t in range(arrival):
        if not (path[t] == goal and path[t + 1] == goal):
            loss += 1
    return loss


@njit(cache=True)
def _grow_paths(paths, length):
    size = paths.shape[1]
    while size < length:
        size *= 2
    out = np.empty((paths.shape[0], size), paths.dtype)
    out[:, :paths.shape[1]] = paths
    return out


@njit(cache=True)
def _replan(nbrs, dist, start, goal, table, paths, arrivals, horizon, bound, max_states,
            deadline, ws):
    """One robot's loss-optimal path among ``table``'s robots (scratch grown as needed)."""
    cons_v, cons_e = no_constraints()
    goal_free = last_visit(table, nbrs.shape[0], goal, horizon) + 1
    while True:
        path, arrival, cost = plan(nbrs, dist, start, goal, table, paths, arrivals, False,
                                   cons_v, cons_e, goal_free, horizon, LOSS, bound,
                                   max_states, deadline, ws)
        if arrival != FULL:
            return path, arrival, cost, ws
        grown = scratch(2 * ws[0].shape[0])
        grown[-1][:] = ws[-1]
        ws = grown


@njit(cache=True)
def _pick(weights, rng):
    total = weights.sum()
    r = rand(rng) * total
    for h in range(weights.shape[0]):
        r -= weights[h]
        if r <= 0.0:
            return h
    return weights.shape[0] - 1


@njit(cache=True)
def _neighbourhood(rule, size, nbrs, D, starts, goals, paths, arrivals, table, rng, tabu,
                   inside, out):
    """Fill ``out`` with up to ``size`` robots by ``rule`` (0 random, 1 delayed robot and
    random walks, 2 intersection); returns how many. ``inside`` (per robot) is cleared."""
    n = starts.shape[0]
    nv = nbrs.shape[0]
    k = 0
    if rule == 1:
        best = -1
        best_delay = 0
        for i in range(n):
            delay = arrivals[i] - D[i, starts[i]]
            if tabu[i] == 0 and delay > best_delay:
                best, best_delay = i, delay
        if best < 0:
            tabu[:] = 0
            rule = 0
        else:
            tabu[best] = 1
            out[0] = best
            inside[best] = 1
            k = 1
            for _ in range(10 * size):
                if k >= size:
                    break
                a = out[int(rand(rng) * k)]
                t = int(rand(rng) * (arrivals[a] + 1))
                v = paths[a, min(t, arrivals[a])]
                while t < arrivals[a] and k < size:
                    deg = 0
                    for d in range(nbrs.shape[1]):
                        w = nbrs[v, d]
                        if w >= 0 and t + 1 + D[a, w] < arrivals[a]:
                            deg += 1
                    if deg == 0:
                        break
                    pick = int(rand(rng) * deg)
                    for d in range(nbrs.shape[1]):
                        w = nbrs[v, d]
                        if w >= 0 and t + 1 + D[a, w] < arrivals[a]:
                            if pick == 0:
                                v = w
                                break
                            pick -= 1
                    t += 1
                    b = at(table, nv, t, v)
                    if b >= 0 and inside[b] == 0:
                        inside[b] = 1
                        out[k] = b
                        k += 1
    if rule == 2:
        v0 = int(rand(rng) * nv)
        for _ in range(nv):
            deg = 0
            for d in range(nbrs.shape[1]):
                if nbrs[v0, d] >= 0:
                    deg += 1
            if deg >= 3:
                break
            v0 = (v0 + 1) % nv
        # the robots on the path cells nearest to the intersection, by BFS
        seen = np.zeros(nv, np.uint8)
        queue = np.empty(nv, np.int32)
        queue[0] = v0
        seen[v0] = 1
        head, tail = 0, 1
        horizon = 0
        for i in range(n):
            horizon = max(horizon, arrivals[i])
        while head < tail and k < size:
            v = queue[head]
            head += 1
            for t in range(horizon + 1):
                b = at(table, nv, t, v)
                if b >= 0 and inside[b] == 0 and k < size:
                    inside[b] = 1
                    out[k] = b
                    k += 1
            for d in range(nbrs.shape[1]):
                w = nbrs[v, d]
                if w >= 0 and seen[w] == 0:
                    seen[w] = 1
                    queue[tail] = w
                    tail += 1
    if rule == 0:
        while k < min(size, n):
            b = int(rand(rng) * n)
            if inside[b] == 0:
                inside[b] = 1
                out[k] = b
                k += 1
    for a in range(k):
        inside[out[a]] = 0
    return k



#: neighbourhood rules (random, delayed robot, intersection) and ALNS's reaction factor
RULES = 3
REACTION = 0.1


@njit(cache=True)
def lns(nbrs, D, starts, goals, paths, arrivals, deadline, seed_state, max_size, max_states):
    """Improve ``paths``/``arrivals`` (a valid solution, changed in place as long as their
    steps fit, else copied) in sum of loss until ``deadline``. Neighbourhoods hold 2, 4,
    ... up to ``max_size`` robots; rule and size are each picked by the loss they removed
    per millisecond.

    Returns ``(paths, arrivals, iterations, accepted)``.
    """
    n = starts.shape[0]
    nv = nbrs.shape[0]
    members = np.ones(n, np.bool_)
    total_steps = 0
    for i in range(n):
        total_steps += arrivals[i] + 1
    table = rebuilt(nv, paths, arrivals, goals, members, total_steps)
    ws = scratch(4096)
    rng = seed_state
    weights = np.ones(RULES)
    n_sizes = 1
    while (2 << n_sizes) <= min(max_size, n):
        n_sizes += 1
    size_weights = np.ones(n_sizes)
    size = 2 << (n_sizes - 1)
    tabu = np.zeros(n, np.int32)
    inside = np.zeros(n, np.int32)
    nb = np.empty(max(size, 1), np.int64)
    old_paths = np.empty((max(size, 1), paths.shape[1]), np.int32)
    old_arr = np.empty(max(size, 1), np.int32)
    new_paths = np.empty((max(size, 1), paths.shape[1]), np.int32)
    new_arr = np.empty(max(size, 1), np.int32)
    iterations = 0
    accepted = 0
    slack = 0  # sum of loss above the lower bound
    for i in range(n):
        slack += path_loss(paths[i], arrivals[i], goals[i]) - D[i, starts[i]]
    while n >= 2 and slack > 0 and now() < deadline:
        iterations += 1
        began = now()
        rule = _pick(weights, rng)
        arm = _pick(size_weights, rng)
        k = _neighbourhood(rule, 2 << arm, nbrs, D, starts, goals, paths, arrivals, table, rng,
                           tabu, inside, nb)
        if k < 2:
            continue
        old = 0
        for a in range(k):
            i = nb[a]
            old += path_loss(paths[i], arrivals[i], goals[i])
            withdraw(table, nv, paths[i], arrivals[i], goals[i])
            members[i] = False
            old_arr[a] = arrivals[i]
            old_paths[a, :arrivals[i] + 1] = paths[i, :arrivals[i] + 1]
        for a in range(k - 1, 0, -1):  # random planning order
            b = int(rand(rng) * (a + 1))
            x = nb[a]
            nb[a] = nb[b]
            nb[b] = x
            x = old_arr[a]
            old_arr[a] = old_arr[b]
            old_arr[b] = x
            row = old_paths[a].copy()
            old_paths[a] = old_paths[b]
            old_paths[b] = row
        horizon = 0
        for i in range(n):
            if members[i]:
                horizon = max(horizon, arrivals[i])
        rest = 0
        for a in range(k):
            rest += D[nb[a], starts[nb[a]]]
        new = 0
        done = 0
        for a in range(k):
            i = nb[a]
            rest -= D[i, starts[i]]
            bound = old - new - rest
            path, arrival, cost, ws = _replan(nbrs, D[i], starts[i], goals[i], table, paths,
                                              arrivals, horizon, bound, max_states,
                                              deadline, ws)
            if arrival < 0:
                break
            if arrival >= new_paths.shape[1]:
                new_paths = _grow_paths(new_paths, arrival + 1)
            if arrival >= paths.shape[1]:
                paths = _grow_paths(paths, arrival + 1)
                old_paths = _grow_paths(old_paths, arrival + 1)
            new_paths[a, :arrival + 1] = path
            new_arr[a] = arrival
            new += cost
            if not room(table, arrival + 1):
                table = rebuilt(nv, paths, arrivals, goals, members, 2 * total_steps)
            # enrol now so the next robots of the neighbourhood avoid it
            enrol(table, nv, i, path, arrival, goals[i])
            paths[i, :arrival + 1] = path
            arrivals[i] = arrival
            members[i] = True
            horizon = max(horizon, arrival)
            done += 1
        if done == k and new <= old:
            if new < old:
                accepted += 1
                slack -= old - new
            gain = float(old - new)
        else:
            for a in range(done):
                i = nb[a]
                withdraw(table, nv, new_paths[a], new_arr[a], goals[i])
                members[i] = False
            for a in range(k):
                i = nb[a]
                paths[i, :old_arr[a] + 1] = old_paths[a, :old_arr[a] + 1]
                arrivals[i] = old_arr[a]
                if not room(table, old_arr[a] + 1):
                    table = rebuilt(nv, paths, arrivals, goals, members, 2 * total_steps)
                enrol(table, nv, i, paths[i], arrivals[i], goals[i])
                members[i] = True
            gain = 0.0
        rate = max(gain, 0.01) / max((now() - began) * 1000.0, 0.001)
        weights[rule] = (1.0 - REACTION) * weights[rule] + REACTION * rate
        size_weights[arm] = (1.0 - REACTION) * size_weights[arm] + REACTION * rate
    return paths, arrivals, iterations, accepted


@njit(cache=True)
def prioritized(nbrs, D, starts, goals, order, max_steps, max_states, deadline):
    """Plan robots one by one in ``order``, each among the paths of those before it.

    Returns ``(status, paths, arrivals)``: 0 solved, 1 a robot found no path, 2 budget
    spent.
    """
    n = starts.shape[0]
    nv = nbrs.shape[0]
    paths = np.empty((n, 64), np.int32)
    arrivals = np.zeros(n, np.int32)
    members = np.zeros(n, np.bool_)
    table = occupancy(nv, 64 * n)
    ws = scratch(4096)
    horizon = 0
    for a in range(n):
        i = order[a]
        path, arrival, _cost, ws = _replan(nbrs, D[i], starts[i], goals[i], table, paths,
                                          arrivals, horizon, max_steps, max_states,
                                          deadline, ws)
        if arrival < 0:
            return (1 if arrival == -1 else 2), paths, arrivals
        if arrival >= paths.shape[1]:
            paths = _grow_paths(paths, arrival + 1)
        paths[i, :arrival + 1] = path
        arrivals[i] = arrival
        if not room(table, arrival + 1):
            table = rebuilt(nv, paths, arrivals, goals, members, 2 * (arrival + 1) * n)
        enrol(table, nv, i, path, arrival, goals[i])
        members[i] = True
        horizon = max(horizon, arrival)
    return 0, paths, arrivals
