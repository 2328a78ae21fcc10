"""Anytime refinement by large neighbourhood search (MAPF-LNS, Li et al., IJCAI-21) on
space-time A* (:mod:`.spacetime`), compiled.

LNS repeatedly takes a few robots out of a solution (a neighbourhood), plans them again one
by one among the others in random order, and keeps the new paths when their sum of loss is
no larger. Neighbourhoods come from three rules, picked adaptively by the improvement each
brought (ALNS): random robots; the most delayed robot and the robots met on random walks
around its path; the robots passing near a random intersection. Memory is linear in
robots x makespan.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.moves import now
from .occupancy import at, enrol, rebuilt, room, withdraw
from .paths import grow_paths, path_loss, replan
from .rng import rand, shuffle
from .spacetime import scratch


@njit(cache=True, nogil=True)
def _pick(weights, rng):
    total = weights.sum()
    r = rand(rng) * total
    for h in range(weights.shape[0]):
        r -= weights[h]
        if r <= 0.0:
            return h
    return weights.shape[0] - 1


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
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
        shuffle(nb, k, rng)  # a random planning order
        for a in range(k):
            i = nb[a]
            old += path_loss(paths[i], arrivals[i], goals[i])
            withdraw(table, nv, paths[i], arrivals[i], goals[i])
            members[i] = False
            old_arr[a] = arrivals[i]
            old_paths[a, :arrivals[i] + 1] = paths[i, :arrivals[i] + 1]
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
            path, _, arrival, cost, ws = replan(nbrs, D[i], starts[i], goals[i], table, paths,
                                                 arrivals, horizon, bound, max_states,
                                                 deadline, ws)
            if arrival < 0:
                break
            if arrival >= new_paths.shape[1]:
                new_paths = grow_paths(new_paths, arrival + 1)
            if arrival >= paths.shape[1]:
                paths = grow_paths(paths, arrival + 1)
                old_paths = grow_paths(old_paths, arrival + 1)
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
