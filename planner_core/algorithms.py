"""The catalogue: algorithm id -> kernel, preset options and what it promises.

A new algorithm is one kernel (or a preset of an existing one) plus one entry here; the
API, CLI, page and benchmarks read this table.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from .errors import InvalidRequest
from .options import HEURISTICS, PlanOptions
from .search.bidirectional import bidirectional
from .search.kernel import (ANY_ANGLE, GRID, HEAP, JUMP, JUMP_TABLE, RADIX, KernelResult,
                            search)

PAPER = ("Cao, Guo, Zhang, Lu, Jiang. An Adaptive A* Algorithm for Mobile Robots Global "
         "Path Planning. Electronics 2026, 15, 2807")

#: the successor generators of the kernels (``planner_core.search.kernel``), plus the
#: two-sided search of ``planner_core.search.bidirectional``
SUCCESSORS = {"grid": GRID, "jump": JUMP, "jump_table": JUMP_TABLE, "any_angle": ANY_ANGLE,
              "two_sided": None}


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
    #: a key of :data:`SUCCESSORS`: how the kernel generates a node's successors
    successors: str
    defaults: dict[str, Any] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)
    needs_admissible: bool = False
    any_angle: bool = False
    #: what the algorithm needs of the options and the map: ``connectivity`` and
    #: ``corner_cutting`` values, ``uniform_cost`` (no cost layer); with the reason
    requires: dict[str, Any] = field(default_factory=dict)
    requires_why: str = ""

    def run(self, sg, start: int, goal: int, o: PlanOptions, max_expansions: int,
            deadline: float, expanded_mask: bool) -> KernelResult:
        """Search ``sg`` between flat indices with options ``o``. The open list is the
        radix heap wherever keys never decrease (JPS, and grid searches with weight 1
        and a consistent heuristic), else the binary heap."""
        if self.successors == "two_sided":
            return bidirectional(sg, start, goal, connectivity=o.connectivity,
                                 corner_cutting=o.corner_cutting,
                                 hkind=HEURISTICS[o.heuristic_name],
                                 max_expansions=max_expansions, deadline=deadline,
                                 expanded_mask=expanded_mask)
        succ = SUCCESSORS[self.successors]
        queue = RADIX if succ in (JUMP, JUMP_TABLE) or (succ == GRID and o.monotone) else HEAP
        return search(sg, start, goal, succ=succ, queue=queue, connectivity=o.connectivity,
                      corner_cutting=o.corner_cutting, hkind=HEURISTICS[o.heuristic_name],
                      weight=1.0 if o.adaptive else float(o.weight), adaptive=o.adaptive,
                      max_expansions=max_expansions, deadline=deadline,
                      expanded_mask=expanded_mask)

    def check(self, o: PlanOptions, uniform_cost: bool) -> None:
        """Raise INVALID_REQUEST when the options or the map are a combination this
        algorithm cannot honour."""
        have = {"connectivity": o.connectivity, "corner_cutting": o.corner_cutting,
                "uniform_cost": uniform_cost}
        for name, value in self.requires.items():
            if have[name] != value:
                shown = "a cost layer" if name == "uniform_cost" else f"{name}={have[name]!r}"
                raise InvalidRequest(f"{self.id} cannot plan with {shown}: "
                    f"{self.requires_why}", {"algorithm": self.id, "option": name,
                                             "value": have[name], "required": value})

    def base_options(self) -> PlanOptions:
        """The preset: defaults and fixed values (PlanOptions are immutable, so shared)."""
        return _preset(self.id)

    def promise(self, o: PlanOptions) -> tuple[bool, float | None]:
        """``(optimal, suboptimality_bound)`` for options ``o`` (cached: options are
        immutable)."""
        return _promise(self.id, o)

    def optimal(self, o: PlanOptions) -> bool:
        """True when the grid path is guaranteed minimum-length for options ``o``."""
        return (not self.any_angle and not o.adaptive and o.weight == 1.0
                and o.heuristic_ratio() <= 1.0)

    def suboptimality_bound(self, o: PlanOptions) -> float | None:
        """Proven bound on grid length / optimal length, or None when none is proven.

        Weighted A* with a consistent heuristic and no re-expansion stays within its
        weight; inadmissible heuristics and the adaptive weight carry no proven bound.
        """
        if o.heuristic_ratio() > 1.0 or o.adaptive:
            return None
        if self.any_angle:
            return 1.0   # never longer than the grid-optimal path
        return float(o.weight)

    def as_dict(self) -> dict[str, Any]:
        o = self.base_options()
        return {"id": self.id, "name": self.name, "description": self.description,
                "optimal": self.optimal(o), "any_angle": self.any_angle,
                "suboptimality_bound": self.suboptimality_bound(o),
                "reference": self.reference, "defaults": o.as_dict(),
                "fixed": dict(self.fixed), "requires": dict(self.requires)}


#: what JPS and JPS+ fix and require: their jump rules are the no-corner-cutting,
#: uniform-cost, 8-connected model's
JUMP_RULES: dict[str, Any] = dict(
    fixed={"heuristic": "octile", "weight": 1.0},
    requires={"connectivity": 8, "corner_cutting": False, "uniform_cost": True},
    requires_why="its jump rules are for uniform-cost 8-connected grids without corner "
                 "cutting; use astar")

_ENTRIES = [
    Algorithm(
        "adaptive_astar", "Adaptive A* (Cao et al. 2026)",
        "The paper's algorithm: f = g + ω(n)·h with ω(n) = ln(1 + e^(d/D)), h = mean of the "
        "Euclidean and Manhattan distances, then redundant point deletion. Fast, not optimal: "
        "the weight exceeds 1 far from the goal and the heuristic overestimates diagonals.",
        PAPER, "grid",
        defaults={"heuristic": "mean_euclid_manhattan", "weight": "adaptive",
                  "smoothing": "redundant_point_deletion"}),
    Algorithm(
        "astar", "A*",
        "A* with a configurable heuristic (octile for 8-connected grids, Manhattan for "
        "4-connected by default), weight and smoothing; optimal with an admissible "
        "heuristic and weight 1. Every ablation of the paper is this entry with options.",
        "Hart, Nilsson, Raphael. A Formal Basis for the Heuristic Determination of Minimum "
        "Cost Paths. IEEE Trans. SSC 4(2), 1968", "grid"),
    Algorithm(
        "dijkstra", "Dijkstra",
        "Uniform-cost search (A* with a zero heuristic): optimal, expands every node "
        "closer than the goal.",
        "Dijkstra. A note on two problems in connexion with graphs. Numer. Math. 1, 1959",
        "grid", fixed={"heuristic": "zero", "weight": 1.0}),
    Algorithm(
        "bidirectional_astar", "Bidirectional A*",
        "A* from both ends with the symmetric stopping rule (stop when a side's smallest key "
        "reaches the best meeting cost), so the path is optimal, unlike stopping at the "
        "first meeting.",
        "Goldberg, Harrelson. Computing the Shortest Path: A* Search Meets Graph Theory. "
        "SODA 2005", "two_sided", fixed={"weight": 1.0}, needs_admissible=True),
    Algorithm(
        "weighted_astar", "Weighted A*",
        "A* with f = g + w·h (default w = 1.5): fewer expansions, path at most w times the "
        "optimal length with an admissible heuristic.",
        "Pohl. Heuristic search viewed as path finding in a graph. Artif. Intell. 1, 1970",
        "grid", defaults={"weight": 1.5}),
    Algorithm(
        "jps", "Jump Point Search",
        "Optimal like A*, much faster on uniform-cost 8-connected grids: it jumps along "
        "straight and diagonal lines and expands only jump points (the expanded-node count "
        "counts those). Rules for the no-corner-cutting model; no cost layers.",
        "Harabor, Grastien. Online Graph Pruning for Pathfinding on Grid Maps. AAAI 2011",
        "jump", **JUMP_RULES),
    Algorithm(
        "jps_plus", "JPS+ (precomputed jumps)",
        "Jump Point Search with every jump read from a table built once per map (16 bytes "
        "a cell, built when a map is stored, or on first use): the same optimal paths as "
        "jps, with no scanning at query time. Same rules and limits as jps.",
        "Harabor, Grastien. Improving Jump Point Search. ICAPS 2014; Rabin, Silva. JPS+: "
        "An Extreme A* Speed Optimization for Static Uniform Cost Grids. Game AI Pro 2, 2015",
        "jump_table", **JUMP_RULES),
    Algorithm(
        "theta_star", "Theta*",
        "Any-angle paths: A* whose nodes may link to their grandparent when the segment has "
        "line of sight (as strict as smoothing, with robot clearance). Never longer than the "
        "grid-optimal path; waypoints are the segment ends. No cost layers.",
        "Nash, Daniel, Koenig, Felner. Theta*: Any-Angle Path Planning on Grids. AAAI 2007",
        "any_angle", fixed={"heuristic": "euclidean", "weight": 1.0}, any_angle=True,
        requires={"uniform_cost": True},
        requires_why="it measures segments by length only; use astar"),
]

#: id -> Algorithm, in the order the API lists them
ALGORITHMS: dict[str, Algorithm] = {a.id: a for a in _ENTRIES}

@lru_cache(maxsize=None)
def _preset(algorithm: str) -> PlanOptions:
    spec = ALGORITHMS[algorithm]
    return PlanOptions(**{**spec.defaults, **spec.fixed})


@lru_cache(maxsize=1024)
def _promise(algorithm: str, o: PlanOptions) -> tuple[bool, float | None]:
    spec = ALGORITHMS[algorithm]
    return spec.optimal(o), spec.suboptimality_bound(o)


#: the rows of the paper's comparison tables that we can run
PAPER_ALGORITHMS = ("astar", "dijkstra", "bidirectional_astar", "adaptive_astar")
