"""The catalogue (GET /v1/algorithms) and the health answers."""
from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class AlgorithmInfo(BaseModel):
    id: str
    name: str
    description: str
    optimal: bool
    any_angle: bool
    suboptimality_bound: float | None
    reference: str
    defaults: dict[str, Any]
    fixed: dict[str, Any]
    requires: dict[str, Any]


class OptionVocabulary(BaseModel):
    names: list[str]
    heuristics: list[str]
    smoothing: list[str]
    connectivity: list[int]


class FleetAlgorithmInfo(BaseModel):
    name: str
    summary: str
    complete: bool = Field(..., description="finds a plan whenever one exists (given time)")
    optimal_in: str | None = Field(..., description="the sum it minimises exactly")
    anytime: bool = Field(..., description="improves its plan until time_limit_ms")


class AlgorithmsResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "algorithms": [{"id": "astar", "name": "A*", "description": "…", "optimal": True,
                        "any_angle": False, "suboptimality_bound": 1.0, "reference": "…",
                        "defaults": {"connectivity": 8}, "fixed": {}, "requires": {}}],
        "paper_algorithms": ["astar", "dijkstra", "bidirectional_astar", "adaptive_astar"],
        "options": {"names": ["connectivity"], "heuristics": ["octile"],
                    "smoothing": ["none"], "connectivity": [4, 8]},
        "fleet_algorithms": [{"name": "lacam", "summary": "…", "complete": True,
                              "optimal_in": None, "anytime": True}]}]})
    algorithms: list[AlgorithmInfo]
    paper_algorithms: list[str]
    options: OptionVocabulary
    fleet_algorithms: list[FleetAlgorithmInfo] = Field(..., description="POST /v1/fleet/*; "
                                                       "the first is the default")


class KernelGroup(BaseModel):
    """One group of compiled kernels (planner_core.compiled)."""
    ready: bool
    #: seconds it took to compile or load from numba's cache, once ready
    seconds: float | None = None
    #: kernels the serving process compiled itself, once ready (0: all loaded from the
    #: cache that the warm-up's child process filled)
    compiled: int | None = None


class Status(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"status": "ok"}]})
    status: Literal["ok", "ready", "warming", "store_unavailable"]
    #: (readyz) each kernel group: grid (every A*/Dijkstra variant, cost matrices), jump
    #: (jps), jump_table (jps_plus), any_angle (theta_star), two_sided
    #: (bidirectional_astar), fleet; a request that needs a group not ready yet gets 503
    #: NOT_READY
    kernels: dict[str, KernelGroup] | None = None
