"""Planning options: one parser and validator for every algorithm.

Each option has a unit and a default here; an algorithm's preset (``algorithms.py``) may set
other defaults or fix values, and explicit options override presets. A value an algorithm
cannot honour is an ``INVALID_REQUEST`` error naming the option, never silently ignored.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from .clearance import MAX_RADIUS
from .errors import PlanningError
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
    max_expansions: int | None = None
    timeout_ms: float | None = None

    @property
    def heuristic_name(self) -> str:
        if self.heuristic is not None:
            return self.heuristic
        return "octile" if self.connectivity == 8 else "manhattan"

    @property
    def adaptive(self) -> bool:
        return self.weight == "adaptive"

    def heuristic_ratio(self) -> float:
        """Largest ratio of the heuristic to the true distance on an empty grid.

        ≤ 1 means admissible (and, for these heuristics, consistent).
        """
        name = self.heuristic_name
        if self.connectivity == 4:
            return 1.0 if name != "zero" else 0.0
        return {"zero": 0.0, "octile": 1.0, "euclidean": 1.0, "chebyshev": 1.0,
                "manhattan": math.sqrt(2.0),
                "mean_euclid_manhattan": (1.0 + math.sqrt(2.0)) / 2.0}[name]

    def as_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["heuristic"] = self.heuristic_name
        return d


OPTION_NAMES = tuple(f.name for f in fields(PlanOptions))
#: largest max_expansions accepted (more than any grid has cells)
MAX_EXPANSIONS = 10 ** 12


def _bad(option: str, value: Any, reason: str) -> PlanningError:
    return PlanningError("INVALID_REQUEST", f"option {option!r}: {reason}",
                         {"option": option, "value": _jsonable(value), "reason": reason})


def _jsonable(v: Any) -> Any:
    if isinstance(v, (str, int, bool)) or v is None:
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else str(v)
    return repr(v)[:200]


def _number(name: str, v: Any, *, minimum: float, integer: bool = False,
            strict: bool = False) -> float | int:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _bad(name, v, "must be a number")
    if not math.isfinite(v):
        raise _bad(name, v, "must be finite")
    if integer and v != int(v):
        raise _bad(name, v, "must be a whole number")
    if v < minimum or (strict and v == minimum):
        raise _bad(name, v, f"must be {'>' if strict else '>='} {minimum:g}")
    return int(v) if integer else float(v)


def _boolean(name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise _bad(name, v, "must be true or false")
    return v


def parse_options(raw: dict[str, Any], base: PlanOptions) -> PlanOptions:
    """Apply the explicit options ``raw`` on top of ``base``, checking each value."""
    if not isinstance(raw, dict):
        raise PlanningError("INVALID_REQUEST", "options must be an object",
                            {"value": _jsonable(raw)})
    if not raw:
        return base
    unknown = sorted(set(raw) - set(OPTION_NAMES))
    if unknown:
        raise PlanningError("INVALID_REQUEST", f"unknown option(s): {', '.join(unknown)}",
                            {"unknown": unknown, "known": list(OPTION_NAMES)})
    out: dict[str, Any] = {}
    for name, v in raw.items():
        if name == "connectivity":
            if isinstance(v, bool) or v not in (4, 8):
                raise _bad(name, v, "must be 4 or 8")
            out[name] = int(v)
        elif name in ("corner_cutting", "allow_unknown"):
            out[name] = _boolean(name, v)
        elif name == "heuristic":
            if v is not None and v not in HEURISTICS:
                raise _bad(name, v, f"must be one of {', '.join(HEURISTICS)}")
            out[name] = v
        elif name == "weight":
            out[name] = v if v == "adaptive" else _number(name, v, minimum=1.0)
        elif name == "smoothing":
            if v not in SMOOTHING:
                raise _bad(name, v, f"must be one of {', '.join(SMOOTHING)}")
            out[name] = v
        elif name == "unknown_cost":
            out[name] = _number(name, v, minimum=1.0)
        elif name in ("inflation_radius", "goal_tolerance"):
            out[name] = _number(name, v, minimum=0.0)
        elif name == "robot_radius_m":
            out[name] = None if v is None else _number(name, v, minimum=0.0)
        elif name == "max_expansions":
            out[name] = None if v is None else _number(name, v, minimum=1, integer=True)
            if out[name] is not None and out[name] > MAX_EXPANSIONS:
                raise _bad(name, v, f"must be at most {MAX_EXPANSIONS:g}")
        elif name == "timeout_ms":
            out[name] = None if v is None else _number(name, v, minimum=0, strict=True)
    opts = replace(base, **out)
    if opts.connectivity == 4 and opts.corner_cutting:
        raise _bad("corner_cutting", True, "needs connectivity 8")
    if opts.robot_radius_m is not None and opts.inflation_radius:
        raise _bad("robot_radius_m", opts.robot_radius_m,
                   "give either robot_radius_m or inflation_radius, not both")
    if opts.inflation_radius > MAX_RADIUS:
        raise _bad("inflation_radius", opts.inflation_radius,
                   f"must be at most {MAX_RADIUS:g} cells")
    if opts.goal_tolerance > 1024:
        raise _bad("goal_tolerance", opts.goal_tolerance, "must be at most 1024 cells")
    return opts
