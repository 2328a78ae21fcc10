"""The catalogue: algorithm id -> kernel, preset options and what it promises.

A new algorithm is one kernel (or a preset of an existing one) plus one entry here; the
API, CLI, page and benchmarks read this table.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from .options import ADAPTIVE_WEIGHT_MAX, HEURISTICS, PlanOptions
from .search.best_first import best_first
from .search.bidirectional import bidirectional

PAPER = ("Cao, Guo, Zhang, Lu, Jiang. An Adaptive A* Algorithm for Mobile Robots Global "
         "Path Planning. Electronics 2026, 15, 2807")


def _run_best_first(sg, start, goal, o: PlanOptions, max_expansions: int, deadline: float,
                    want_closed: bool):
    return best_first(sg, start, goal, n_dirs=o.connectivity,
                      corner_cutting=o.corner_cutting, hkind=HEURISTICS[o.heuristic_name],
                      weight=1.0 if o.adaptive else float(o.weight), adaptive=o.adaptive,
                      max_expansions=max_expansions, deadline=deadline,
                      want_closed=want_closed)


def _run_bidirectional(sg, start, goal, o: PlanOptions, max_expansions: int, deadline: float,
                       want_closed: bool):
    return bidirectional(sg, start, goal, n_dirs=o.connectivity,
                         corner_cutting=o.corner_cutting, hkind=HEURISTICS[o.heuristic_name],
                         max_expansions=max_expansions, deadline=deadline,
                         want_closed=want_closed)


@dataclass(frozen=True)
class Algorithm:
    """One catalogue entry.

    ``defaults`` are preset options (explicit options override them); ``fixed`` are options
    the algorithm cannot change (an explicit different value is an error); with
    ``needs_admissible`` the heuristic must never overestimate, or the promise of
    optimality would be false.
    """

    id: str
    name: str
    description: str
    reference: str
    run: Callable[..., Any]
    defaults: dict[str, Any] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)
    needs_admissible: bool = False
    any_angle: bool = False

    def base_options(self) -> PlanOptions:
        return PlanOptions(**{**self.defaults, **self.fixed})

    def optimal(self, o: PlanOptions) -> bool:
        """True when the grid path is guaranteed minimum-length for options ``o``."""
        return not o.adaptive and o.weight == 1.0 and o.heuristic_ratio() <= 1.0

    def suboptimality_bound(self, o: PlanOptions) -> float | None:
        """Proven bound on grid length / optimal length, or None when none is proven.

        Weighted A* with a consistent heuristic and no re-expansion stays within its
        weight; inadmissible heuristics and the adaptive weight carry no proven bound.
        """
        if o.heuristic_ratio() > 1.0 or o.adaptive:
            return None
        return float(o.weight)

    def as_dict(self) -> dict[str, Any]:
        o = self.base_options()
        return {"id": self.id, "name": self.name, "description": self.description,
                "optimal": self.optimal(o), "any_angle": self.any_angle,
                "suboptimality_bound": self.suboptimality_bound(o),
                "reference": self.reference, "defaults": o.as_dict(),
                "fixed": dict(self.fixed)}


_ENTRIES = [
    Algorithm(
        "adaptive_astar", "Adaptive A* (Cao et al. 2026)",
        "The paper's algorithm: f = g + ω(n)·h with ω(n) = ln(1 + e^(d/D)), h = mean of the "
        "Euclidean and Manhattan distances, then redundant point deletion. Fast, not optimal: "
        "the weight exceeds 1 far from the goal and the heuristic overestimates diagonals.",
        PAPER, _run_best_first,
        defaults={"heuristic": "mean_euclid_manhattan", "weight": "adaptive",
                  "smoothing": "redundant_point_deletion"}),
    Algorithm(
        "astar", "A*",
        "A* with a configurable heuristic (octile for 8-connected grids, Manhattan for "
        "4-connected by default), weight and smoothing; optimal with an admissible "
        "heuristic and weight 1. Every ablation of the paper is this entry with options.",
        "Hart, Nilsson, Raphael. A Formal Basis for the Heuristic Determination of Minimum "
        "Cost Paths. IEEE Trans. SSC 4(2), 1968", _run_best_first),
    Algorithm(
        "dijkstra", "Dijkstra",
        "Uniform-cost search (A* with a zero heuristic): optimal, expands every node "
        "closer than the goal.",
        "Dijkstra. A note on two problems in connexion with graphs. Numer. Math. 1, 1959",
        _run_best_first, fixed={"heuristic": "zero", "weight": 1.0}),
    Algorithm(
        "bidirectional_astar", "Bidirectional A*",
        "A* from both ends with the symmetric stopping rule (stop when a side's smallest key "
        "reaches the best meeting cost), so the path is optimal, unlike stopping at the "
        "first meeting.",
        "Goldberg, Harrelson. Computing the Shortest Path: A* Search Meets Graph Theory. "
        "SODA 2005", _run_bidirectional, fixed={"weight": 1.0}, needs_admissible=True),
    Algorithm(
        "weighted_astar", "Weighted A*",
        "A* with f = g + w·h (default w = 1.5): fewer expansions, path at most w times the "
        "optimal length with an admissible heuristic.",
        "Pohl. Heuristic search viewed as path finding in a graph. Artif. Intell. 1, 1970",
        _run_best_first, defaults={"weight": 1.5}),
]

#: id -> Algorithm, in the order the API lists them
ALGORITHMS: dict[str, Algorithm] = {a.id: a for a in _ENTRIES}

#: the rows of the paper's comparison tables that we can run
PAPER_ALGORITHMS = ("astar", "dijkstra", "bidirectional_astar", "adaptive_astar")
