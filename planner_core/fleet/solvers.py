"""The fleet solvers' catalogue: one entry per algorithm with its promise, and the runner
that turns an instance into timed paths.

A runner takes a :class:`Instance` (vertices, distance tables, deadline, options) and
returns an :class:`Outcome`, or raises the library error that says why not.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..clock import clock
from ..errors import FleetUnsolved, NoValidPath, Timeout
from . import cbs, lacam, lns, pibt, prioritized, scatter
from .models import OMNI
from .paths import UNBOUNDED
from .rng import seed_state

#: LaCAM's high-level nodes hold a configuration and priorities: 8 bytes per robot each;
#: the search stops (TIMEOUT, reason max_nodes) past this many bytes of them
LACAM_BYTES = 256 * 2 ** 20
#: largest neighbourhood of the LNS refinement (it adapts 2, 4, ... up to this)
LNS_MAX_SIZE = 8
#: states one space-time search may expand (LNS, prioritized planning, CBS)
MAX_STATES = 200_000


@dataclass
class Instance:
    """A fleet query on the fleet graph: ``starts``/``goals`` vertices, ``D`` the
    ``[robot, vertex]`` distance tables (uint16 or int32: kernels widen before they
    subtract), ``deadline`` a perf_counter value;
    ``reserve_s_per_step`` the seconds per path step that the caller spends on the answer
    after the solver (refinement stops early enough to leave them); ``model`` the robot
    model's id (:mod:`.models`) and ``headings`` the robots' start headings."""
    nbrs: np.ndarray
    D: np.ndarray
    starts: np.ndarray
    goals: np.ndarray
    began: float
    deadline: float
    seed: int
    refine: bool
    reserve_s_per_step: float = 0.0
    model: int = OMNI
    headings: np.ndarray | None = None

    def elapsed_ms(self) -> float:
        return (time.perf_counter() - self.began) * 1000.0


@dataclass
class Outcome:
    """Timed vertex paths (t = 0 to each arrival) and how they were found; ``headings``
    per step when the solver moved robots by the rotation model itself (None: it planned
    cells)."""
    paths: list[np.ndarray]
    first_solution_ms: float
    #: proven optimal in sum of costs
    optimal: bool = False
    stats: dict[str, int] = field(default_factory=dict)
    headings: list[np.ndarray] | None = None


@dataclass(frozen=True)
class FleetSolver:
    name: str
    summary: str
    complete: bool
    #: the sum it minimises exactly, or None
    optimal_in: str | None
    anytime: bool
    run: Callable[[Instance], Outcome]

    def describe(self) -> dict:
        return {"name": self.name, "summary": self.summary, "complete": self.complete,
                "optimal_in": self.optimal_in, "anytime": self.anytime}


def paths_of(configs: np.ndarray, goals: np.ndarray) -> list[np.ndarray]:
    """Per robot, its column of ``configs`` up to its last arrival on its goal."""
    out = []
    for i in range(configs.shape[1]):
        away = np.flatnonzero(configs[:, i] != goals[i])
        arrival = 0 if len(away) == 0 else int(away[-1]) + 1
        out.append(configs[:arrival + 1, i].copy())
    return out


def _as_arrays(paths: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    width = max(len(p) for p in paths)
    out = np.zeros((len(paths), width), np.int32)
    arrivals = np.zeros(len(paths), np.int32)
    for i, p in enumerate(paths):
        out[i, :len(p)] = p
        arrivals[i] = len(p) - 1
    return out, arrivals


def _refined(ins: Instance, paths: list[np.ndarray], stats: dict) -> list[np.ndarray]:
    """LNS on a first solution until the deadline, less the answer's reserve for paths of
    this length (refinement only shortens them)."""
    end = ins.deadline - ins.reserve_s_per_step * sum(len(p) for p in paths)
    if not ins.refine or clock() >= end:
        return paths
    arr, arrivals = _as_arrays(paths)
    arr, arrivals, iterations, accepted = lns.lns(
        ins.nbrs, ins.D, ins.starts, ins.goals, arr, arrivals, end,
        seed_state(ins.seed + 1), LNS_MAX_SIZE, MAX_STATES)
    stats.update(refine_iterations=int(iterations), refine_improvements=int(accepted))
    return [arr[i, :arrivals[i] + 1].copy() for i in range(len(paths))]


def _run_lacam(ins: Instance) -> Outcome:
    n = len(ins.starts)
    smap = scatter.build(ins.nbrs, ins.D, ins.starts, ins.goals, seed_state(ins.seed + 2),
                         ins.began + (ins.deadline - ins.began) / 4, scatter.MARGIN)
    max_nodes = max(1024, LACAM_BYTES // (8 * n + 40))
    status, configs, nodes, lnodes = lacam.search(
        ins.nbrs, ins.D, ins.starts, ins.goals, np.stack([seed_state(ins.seed)]), True, smap,
        ins.deadline, max_nodes)
    stats = {"high_level_nodes": int(nodes), "low_level_nodes": int(lnodes)}
    if status == lacam.TIMED_OUT:
        raise Timeout("no conflict-free plan found before the deadline",
                      {"reason": "deadline", **stats})
    if status == lacam.OUT_OF_NODES:
        raise Timeout(f"no conflict-free plan found within {LACAM_BYTES // 2 ** 20} MB of "
                      "search nodes", {"reason": "max_nodes", **stats})
    if status == lacam.UNSOLVABLE:
        raise NoValidPath("no conflict-free plan exists for these starts and goals "
                          "(every configuration was searched)", stats)
    first = ins.elapsed_ms()
    return Outcome(_refined(ins, paths_of(configs, ins.goals), stats), first, stats=stats)


def _run_pibt(ins: Instance) -> Outcome:
    max_steps = 4 * (ins.nbrs.shape[0] + len(ins.starts))
    solved, configs = pibt.solve(ins.nbrs, ins.D, ins.starts, ins.goals, seed_state(ins.seed),
                                 max_steps, ins.deadline)
    if not solved:
        if clock() >= ins.deadline:
            raise Timeout("PIBT did not bring every robot home before the deadline",
                          {"reason": "deadline", "steps": len(configs) - 1})
        raise FleetUnsolved("PIBT did not bring every robot home (it is incomplete; "
                            "lacam is complete)", {"steps": len(configs) - 1})
    return Outcome(paths_of(configs, ins.goals), ins.elapsed_ms(),
                   stats={"steps": len(configs) - 1})


def _run_prioritized(ins: Instance) -> Outcome:
    n = len(ins.starts)
    order = np.argsort(-ins.D[np.arange(n), ins.starts].astype(np.int64), kind="stable")
    rng = np.random.default_rng(ins.seed)
    attempts = 0
    headings = np.zeros(n, np.int64) if ins.headings is None else ins.headings
    while True:
        attempts += 1
        status, arr, heads, arrivals = prioritized.prioritized(
            ins.nbrs, ins.D, ins.starts, ins.goals, order, UNBOUNDED, MAX_STATES,
            ins.deadline, ins.model, headings)
        if status == 0:
            paths = [arr[i, :arrivals[i] + 1].copy() for i in range(n)]
            turned = None if ins.model == OMNI else [
                heads[i, :arrivals[i] + 1].copy() for i in range(n)]
            return Outcome(paths, ins.elapsed_ms(), stats={"orders_tried": attempts},
                           headings=turned)
        if clock() >= ins.deadline:
            raise FleetUnsolved("prioritized planning found no order in which every robot "
                                "has a path before the deadline (it is incomplete; lacam "
                                "is complete)", {"orders_tried": attempts})
        order = rng.permutation(n)


def _run_cbs(ins: Instance) -> Outcome:
    try:
        paths, expanded = cbs.solve(ins.nbrs, ins.D, ins.starts, ins.goals, ins.deadline,
                                    MAX_STATES)
    except cbs.Spent:
        raise Timeout("CBS did not prove an optimal plan before the deadline (it is meant "
                      "for small fleets; lacam scales)", {"reason": "deadline"}) from None
    except ValueError as e:
        raise NoValidPath(str(e), {}) from None
    return Outcome(paths, ins.elapsed_ms(), optimal=True, stats={"cbs_nodes": expanded})


#: name -> solver; ``lacam`` is the default
FLEET_ALGORITHMS: dict[str, FleetSolver] = {s.name: s for s in (
    FleetSolver("lacam", "LaCAM (configuration search guided by PIBT), then LNS refinement "
                "of the sum of loss until time_limit_ms", True, None, True, _run_lacam),
    FleetSolver("pibt", "PIBT alone: one step at a time with priority inheritance; fast, "
                "incomplete", False, None, False, _run_pibt),
    FleetSolver("prioritized", "prioritized planning: space-time A* per robot among the "
                "paths of those before it (longest first, then random orders); incomplete",
                False, None, False, _run_prioritized),
    FleetSolver("cbs", "Conflict-Based Search: optimal in sum of costs; for small fleets",
                True, "sum_of_costs", False, _run_cbs),
)}
