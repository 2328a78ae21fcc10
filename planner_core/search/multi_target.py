"""One-to-many Dijkstra: distances from one source to a set of targets, stopping as soon
as every reachable target is settled (the row of a cost matrix). It is the monotone
best-first kernel (radix heap) in its several-targets mode."""
import numpy as np

from .best_first import _search_monotone
from .moves import H_ZERO, NEED_SPACE
from .workspace import POOL


def distances_to(sg, source, targets, *, n_dirs, corner_cutting, max_expansions, deadline):
    """``(status, expanded, distances)``: the shortest path cost from flat ``source`` to
    each flat index of ``targets`` (inf where unreachable)."""
    targets = np.asarray(targets, np.int64)
    uniq, inverse = np.unique(targets, return_inverse=True)
    dist = np.full(uniq.shape[0], np.inf)
    with POOL.take(sg.blocked.shape[0]) as ws:
        while True:
            dist[:] = np.inf
            status, expanded = _search_monotone(
                sg.moves(n_dirs, corner_cutting), sg.cost, sg.stride, source, -1, uniq, dist,
                H_ZERO, 1.0, max_expansions, deadline, ws.g, ws.mark, ws.pdir,
                ws.next_generation(), *ws.radix)
            if status != NEED_SPACE:
                break
            ws.grow_radix()
    return status, expanded, dist[inverse]
