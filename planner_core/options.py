"""Planning options: one parser and validator for every algorithm.

Each option has a unit and a default here; an algorithm's preset (``algorithms.py``) may set
other defaults or fix values, and explicit options override presets. A value an algorithm
cannot honour is an ``INVALID_REQUEST`` error naming the option, never silently ignored.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property, lru_cache
from typing import Any

from .clearance import MAX_RADIUS
from . import numbers
from .errors import InvalidRequest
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



@dataclass(frozen=True)
class PlanOptions:
    """Resolved options of one planning call.

    connectivity : 4 or 8 neighbours.
    corner_cutting : allow a diagonal step past blocked orthogonal neighbours (8 only).
    heuristic : a key of :data:`HEURISTICS`; ``None`` = octile for 8, manhattan for 4.
    weight : constant heuristic weight ≥ 1, or ``"adaptive"`` for ω(n) = ln(1 + e^(d/D)).
    smoothing : ``"none"`` or ``"redundant_point_deletion"``.
    allow_unknown : plan through unknown cells (else they are obstacles).
    unknown_cost : step multiplier (≥ 1) for unknown cells when they are allowed.
    inflation_radius : robot clearance in cells: no path cell, and no point of a smoothed
        or any-angle segment, comes closer than this to an obstacle.
    robot_radius_m : the same clearance in metres (maps with a resolution).
    goal_tolerance : cells; when the goal is blocked or unreachable, plan to the nearest
        reachable free cell within this distance of it instead.
    start_tolerance : cells; when the start lies inside the robot clearance (free, but
        closer than ``inflation_radius`` to an obstacle: a robot localised there), plan
        from the nearest cell within this distance that the clearance leaves free.
    max_expansions : stop with TIMEOUT after this many expanded nodes (None = no limit).
    timeout_ms : stop with TIMEOUT after this much planning time in ms (None = no limit).
    """

    connectivity: int = 8
    corner_cutting: bool = False
    heuristic: str | None = None
    weight: float | str = 1.0
    smoothing: str = "none"
    allow_unknown: bool = False
    unknown_cost: float = 1.0
    inflation_radius: float = 0.0
    robot_radius_m: float | None = None
    goal_tolerance: float = 0.0
    start_tolerance: float = 0.0
    max_expansions: int | None = None
    timeout_ms: float | None = None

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


OPTION_NAMES = tuple(f.name for f in fields(PlanOptions))
#: largest max_expansions accepted (more than any grid has cells)
MAX_EXPANSIONS = 10 ** 12
#: largest goal tolerance, cells
MAX_GOAL_TOLERANCE = 1024.0


def bad_option(option: str, value: Any, reason: str) -> InvalidRequest:
    return InvalidRequest(f"option {option!r}: {reason}",
                          {"option": option, "value": jsonable(value), "reason": reason})


def jsonable(v: Any) -> Any:
    if isinstance(v, (str, int, float, bool)) or v is None:
        return numbers.shown(v)
    return repr(v)[:200]


def number(name: str, v: Any, *, minimum: float, maximum: float = math.inf,
            integer: bool = False, strict: bool = False) -> float | int:
    """An option's number (:func:`planner_core.numbers.number`)."""
    return numbers.number(v, name, minimum=minimum, maximum=maximum, integer=integer,
                          strict=strict, refuse=bad_option)


def boolean(name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise bad_option(name, v, "must be true or false")
    return v


def choice(name: str, v: Any, allowed, nullable: bool = False):
    if v is None and nullable:
        return None
    if not isinstance(v, str) or v not in allowed:
        raise bad_option(name, v, f"must be one of {', '.join(allowed)}"
                            + (" (or null)" if nullable else ""))
    return v


def optional(parse):
    return lambda name, v: None if v is None else parse(name, v)


def _connectivity(name: str, v: Any) -> int:
    if type(v) is not int or v not in (4, 8):
        raise bad_option(name, v, "must be 4 or 8")
    return v


def _weight(name: str, v: Any) -> float | str:
    if isinstance(v, str):
        if v == "adaptive":
            return v
        raise bad_option(name, v, 'must be a number >= 1 or "adaptive"')
    return number(name, v, minimum=1.0)


#: option name -> parser(name, raw JSON value) -> value; each checks the JSON type first
_PARSERS = {
    "connectivity": _connectivity,
    "corner_cutting": boolean,
    "allow_unknown": boolean,
    "heuristic": lambda n, v: choice(n, v, tuple(HEURISTICS), nullable=True),
    "weight": _weight,
    "smoothing": lambda n, v: choice(n, v, SMOOTHING),
    "unknown_cost": lambda n, v: number(n, v, minimum=1.0),
    "inflation_radius": lambda n, v: number(n, v, minimum=0.0, maximum=MAX_RADIUS),
    "goal_tolerance": lambda n, v: number(n, v, minimum=0.0, maximum=MAX_GOAL_TOLERANCE),
    "start_tolerance": lambda n, v: number(n, v, minimum=0.0, maximum=MAX_GOAL_TOLERANCE),
    "robot_radius_m": optional(lambda n, v: number(n, v, minimum=0.0)),
    "max_expansions": optional(lambda n, v: number(n, v, minimum=1, maximum=MAX_EXPANSIONS,
                                                     integer=True)),
    "timeout_ms": optional(lambda n, v: number(n, v, minimum=0, strict=True)),
}


def _nullable(schema: dict) -> dict:
    return {"anyOf": [schema, {"type": "null"}]}


#: the JSON schema of an options object (the service's OpenAPI document shows it), one
#: entry per parser above; units in the descriptions
OPTIONS_SCHEMA: dict[str, Any] = {
    "type": "object", "additionalProperties": False,
    "description": "planning options; an algorithm's preset sets the defaults it needs "
                   "(GET /v1/algorithms), explicit options override it",
    "properties": {
        "connectivity": {"enum": [4, 8], "description": "neighbours (default 8)"},
        "corner_cutting": {"type": "boolean", "description": "allow a diagonal step past "
                           "blocked orthogonal neighbours (8 only; default false)"},
        "heuristic": _nullable({"enum": list(HEURISTICS), "description": "default: octile "
                                "for 8-connected, manhattan for 4-connected grids"}),
        "weight": {"anyOf": [{"type": "number", "minimum": 1}, {"const": "adaptive"}],
                   "description": "f = g + weight·h; adaptive: ω(n) = ln(1 + e^(d/D))"},
        "smoothing": {"enum": list(SMOOTHING)},
        "allow_unknown": {"type": "boolean", "description": "plan through unknown cells"},
        "unknown_cost": {"type": "number", "minimum": 1,
                         "description": "step multiplier in unknown cells when allowed"},
        "inflation_radius": {"type": "number", "minimum": 0, "maximum": MAX_RADIUS,
                             "description": "robot clearance, cells"},
        "robot_radius_m": _nullable({"type": "number", "minimum": 0,
                                     "description": "robot clearance, metres"}),
        "goal_tolerance": {"type": "number", "minimum": 0, "maximum": MAX_GOAL_TOLERANCE,
                           "description": "cells: plan to the nearest reachable free cell "
                                          "this close to a blocked or unreachable goal"},
        "start_tolerance": {"type": "number", "minimum": 0, "maximum": MAX_GOAL_TOLERANCE,
                            "description": "cells: plan from the nearest cell the robot "
                                           "clearance leaves free, this close to a start "
                                           "inside the clearance"},
        "max_expansions": _nullable({"type": "integer", "minimum": 1,
                                     "maximum": MAX_EXPANSIONS}),
        "timeout_ms": _nullable({"type": "number", "exclusiveMinimum": 0,
                                 "description": "planning budget, ms"}),
    },
}
assert set(OPTIONS_SCHEMA["properties"]) == set(_PARSERS) == set(OPTION_NAMES)


def parse_options(raw: dict[str, Any], base: PlanOptions) -> PlanOptions:
    """Apply the explicit options ``raw`` on top of ``base``, checking each value's JSON
    type and range (INVALID_REQUEST naming the option otherwise)."""
    if not isinstance(raw, dict):
        raise InvalidRequest("options must be an object", {"value": jsonable(raw)})
    if not raw:
        return base
    unknown = sorted(str(k)[:100] for k in set(raw) - set(OPTION_NAMES))
    if unknown:
        raise InvalidRequest(f"unknown option(s): {', '.join(unknown)}",
                             {"unknown": unknown, "known": list(OPTION_NAMES)})
    opts = replace(base, **{name: _PARSERS[name](name, v) for name, v in raw.items()})
    if opts.connectivity == 4 and opts.corner_cutting:
        raise bad_option("corner_cutting", True, "needs connectivity 8")
    if opts.robot_radius_m is not None and opts.inflation_radius:
        raise bad_option("robot_radius_m", opts.robot_radius_m,
                   "give either robot_radius_m or inflation_radius, not both")
    return opts
