"""Service settings, read from the environment (prefix ``PLANNER_``) in one place."""
from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO_MAPS = Path(__file__).resolve().parent.parent / "maps"


class Settings(BaseSettings):
    """Every knob of the service; ``PLANNER_<NAME>`` sets ``<name>``."""

    model_config = SettingsConfigDict(env_prefix="PLANNER_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = 8000
    workers: int = 1
    #: where stored maps live (created if missing)
    data_dir: Path = Path("data")
    #: read-only bundled maps (PNG + JSON metadata)
    maps_dir: Path = REPO_MAPS
    #: more read-only map folders (JSON list): PNG + JSON metadata, or MovingAI .map files,
    #: e.g. '["../shared/movingai"]'
    extra_maps_dirs: list[Path] = []
    #: when set, POST/DELETE /v1/maps need it in X-API-Key
    api_key: str | None = None
    #: largest map, in cells (default 4096²)
    max_cells: int = Field(4096 * 4096, ge=1)
    #: largest request body in bytes (default 64 MiB)
    max_request_bytes: int = Field(64 * 1024 * 1024, ge=1024)
    #: planning budget when a request gives no timeout_ms, and the largest it may ask for (ms)
    default_timeout_ms: float = Field(10_000, gt=0)
    max_timeout_ms: float = Field(60_000, gt=0)
    #: planner threads (default: the machine's cores)
    planner_concurrency: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1)
    #: requests allowed to wait for a planner thread before OVERLOADED (503)
    queue_limit: int = Field(32, ge=0)
    #: largest number of queries in one batch request, sources x targets in one cost matrix
    max_batch_queries: int = Field(10_000, ge=1)
    #: parsed maps kept in memory, in cells
    map_cache_cells: int = Field(32 * 1024 * 1024, ge=0)
    #: allowed CORS origins (JSON list); empty = CORS closed
    cors_origins: list[str] = []
    #: compile and warm the kernels at startup (readyz waits for it)
    warm_up: bool = True
