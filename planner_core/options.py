"""Planning options: one parser and validator for every algorithm.

Each option is declared once here (:mod:`.option_spec`: its default, range and help, with
units); an algorithm's preset (``algorithms.py``) may set
other defaults or fix values, and explicit options override presets. A value an algorithm
cannot honour is an ``INVALID_REQUEST`` error naming the option, never silently ignored.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property, lru_cache
from typing import Any

from .clearance import MAX_RADIUS
from .option_spec import (Boolean, Nullable, Number, NumberOr, OneOf, OptionSpec, bad_option,
                          option)
from .search import moves
from .smoothing import SMOOTHING

#: heuristic name -> kernel id
HEURISTICS = {
    "zero": moves.H_ZERO,
    "octile": moves.H_OCTILE,
    "euclidean": moves.H_EUCLIDEAN,
    "manhattan": moves.H_MANHATTAN,
    "chebyshev": moves.H_CHEBYSHEV,
    "mean_euclid_manhattan": moves.H_MEAN_EM,
}
#: largest max_expansions accepted (more than any grid has cells)
MAX_EXPANSIONS = 10 ** 12
#: largest goal tolerance, cells
MAX_GOAL_TOLERANCE = 1024.0


@dataclass(frozen=True)
class PlanOptions:
    """Resolved options of one planning call (each declared once, below: its default,
    the values it takes and its help). The clearance options: no path cell, and no point
    of a smoothed or any-angle segment, comes closer than ``inflation_radius`` (or
    ``robot_radius_m``) to an obstacle."""

    connectivity: int = option(8, OneOf((4, 8)), "neighbours")
    corner_cutting: bool = option(False, Boolean(), "allow a diagonal step past blocked "
                                  "orthogonal neighbours (8 only)")
    heuristic: str | None = option(None, Nullable(OneOf(tuple(HEURISTICS))),
                                   "null: octile for 8-connected, manhattan for 4-connected "
                                   "grids")
    weight: float | str = option(1.0, NumberOr(Number(minimum=1.0), "adaptive"),
                                 "f = g + weight·h; adaptive: ω(n) = ln(1 + e^(d/D))")
    smoothing: str = option("none", OneOf(tuple(SMOOTHING)), "path smoothing")
    allow_unknown: bool = option(False, Boolean(), "plan through unknown cells")
    unknown_cost: float = option(1.0, Number(minimum=1.0), "step multiplier in unknown "
                                 "cells when allowed")
    inflation_radius: float = option(0.0, Number(minimum=0.0, maximum=MAX_RADIUS),
                                     "robot clearance, cells")
    robot_radius_m: float | None = option(None, Nullable(Number(minimum=0.0)),
                                          "robot clearance, metres (maps with a resolution)")
    goal_tolerance: float = option(0.0, Number(minimum=0.0, maximum=MAX_GOAL_TOLERANCE),
                                   "cells: plan to the nearest reachable free cell this "
                                   "close to a blocked or unreachable goal")
    start_tolerance: float = option(0.0, Number(minimum=0.0, maximum=MAX_GOAL_TOLERANCE),
                                    "cells: plan from the nearest cell the robot clearance "
                                    "leaves free, this close to a start inside the "
                                    "clearance (a robot localised there)")
    max_expansions: int | None = option(None, Nullable(Number(minimum=1,
                                                              maximum=MAX_EXPANSIONS,
                                                              integer=True)),
                                        "stop with TIMEOUT after this many expanded nodes")
    timeout_ms: float | None = option(None, Nullable(Number(minimum=0, above=True)),
                                      "planning budget, ms: stop with TIMEOUT past it")

    # options are immutable and asked for these on every query: each is computed once
    # (cached_property writes the instance's __dict__, which a frozen dataclass allows)
    def __hash__(self) -> int:
        return self._hash

    @cached_property
    def _hash(self) -> int:
        return hash(tuple(getattr(self, n) for n in OPTION_NAMES))

    @cached_property
    def heuristic_name(self) -> str:
        if self.heuristic is not None:
            return self.heuristic
        return "octile" if self.connectivity == 8 else "manhattan"

    @cached_property
    def adaptive(self) -> bool:
        return self.weight == "adaptive"

    @cached_property
    def monotone(self) -> bool:
        """Keys never decrease along a search (weight 1 and a consistent heuristic): the
        radix heap applies."""
        return not self.adaptive and self.weight == 1.0 and self.heuristic_ratio() <= 1.0

    def heuristic_ratio(self) -> float:
        """Largest ratio of the heuristic to the true distance on an empty grid.

        ≤ 1 means admissible (and, for these heuristics, consistent).
        """
        return self._ratio

    @cached_property
    def _ratio(self) -> float:
        name = self.heuristic_name
        if self.connectivity == 4:
            return 1.0 if name != "zero" else 0.0
        return {"zero": 0.0, "octile": 1.0, "euclidean": 1.0, "chebyshev": 1.0,
                "manhattan": math.sqrt(2.0),
                "mean_euclid_manhattan": (1.0 + math.sqrt(2.0)) / 2.0}[name]

    def as_dict(self) -> dict[str, Any]:
        """The options by name, the heuristic resolved (a copy: callers may change it)."""
        return dict(_as_dict(self))


@lru_cache(maxsize=1024)
def _as_dict(o: PlanOptions) -> dict[str, Any]:
    d = {f.name: getattr(o, f.name) for f in fields(o)}
    d["heuristic"] = o.heuristic_name
    return d


#: the options' parser and JSON schema
SPEC = OptionSpec(PlanOptions, "planning options; an algorithm's preset sets the defaults "
                  "it needs (GET /v1/algorithms), explicit options override it")
OPTION_NAMES = SPEC.names
#: the JSON schema of an options object (the service's OpenAPI document shows it)
OPTIONS_SCHEMA: dict[str, Any] = SPEC.schema()


def parse_options(raw: dict[str, Any], base: PlanOptions) -> PlanOptions:
    """Apply the explicit options ``raw`` on top of ``base``, checking each value's JSON
    type and range (INVALID_REQUEST naming the option otherwise)."""
    opts = SPEC.parse(raw, base)
    if opts.connectivity == 4 and opts.corner_cutting:
        raise bad_option("corner_cutting", True, "needs connectivity 8")
    if opts.robot_radius_m is not None and opts.inflation_radius:
        raise bad_option("robot_radius_m", opts.robot_radius_m,
                         "give either robot_radius_m or inflation_radius, not both")
    return opts
