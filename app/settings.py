"""Service settings, read from the environment (prefix ``PLANNER_``) in one place."""
from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO = Path(__file__).resolve().parent.parent
REPO_MAPS = REPO / "maps"
MIB = 1024 * 1024


def default_data_dir() -> Path:
    """``data/`` beside the bundled ``maps/`` in a source checkout (whatever directory the
    server starts in), else the user's data directory (``$XDG_DATA_HOME/gridplanner``)."""
    if (REPO / "pyproject.toml").is_file():
        return REPO / "data"
    home = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(home) / "gridplanner"



class Settings(BaseSettings):
    """Every knob of the service; ``PLANNER_<NAME>`` sets ``<name>``. docs/DEPLOY.md lists
    them with their defaults."""

    model_config = SettingsConfigDict(env_prefix="PLANNER_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = 8000
    workers: int = 1
    #: where stored maps live (created if missing); default :func:`default_data_dir`
    data_dir: Path = Field(default_factory=default_data_dir)
    #: the shared map store: redis://host:6379/0 for every replica to share maps, versions
    #: and zones; unset, maps live in data_dir (one machine)
    store_url: str | None = None
    #: versions kept per named map (older ones pruned, unless a running job uses them),
    #: and the age (seconds) past which a version that is not the latest is pruned
    map_versions_kept: int = Field(20, ge=1)
    map_version_max_age_s: float = Field(7 * 86400.0, gt=0)
    #: read-only bundled maps (PNG + JSON metadata)
    maps_dir: Path = REPO_MAPS
    #: more read-only map folders (JSON list): PNG + JSON metadata, or MovingAI .map files,
    #: e.g. '["../shared/movingai"]'
    extra_maps_dirs: list[Path] = []
    #: when set, every request needs one of these keys (comma-separated) in X-API-Key,
    #: except liveness, readiness, the page and (with docs_open) the API docs
    #: (app/access.py); jobs belong to the key that made them. Empty: refused at start
    api_key: str | None = None
    #: /docs, /redoc and /openapi.json need no key (false: they need one too)
    docs_open: bool = True
    #: largest map, in cells (default 4096²)
    max_cells: int = Field(4096 * 4096, ge=1)

    # --- requests ---------------------------------------------------------------------
    #: largest request body in bytes, enforced while reading
    max_request_bytes: int = Field(64 * MIB, ge=1024)
    #: request bodies held in memory at once, over all requests (past it: 503 OVERLOADED)
    max_buffered_bytes: int = Field(256 * MIB, ge=1024)
    #: seconds a client has to send a whole request body (past it: 408 REQUEST_TIMEOUT)
    body_timeout_s: float = Field(30.0, gt=0)
    #: seconds a connection has to send a request's headers, from connecting or from the
    #: end of its previous request (past it: closed)
    header_timeout_s: float = Field(10.0, gt=0)
    #: seconds an idle keep-alive connection is kept open
    keep_alive_s: int = Field(5, ge=1)
    #: open connections; past it the oldest idle one is closed, or the new one gets 503
    max_connections: int = Field(512, ge=8)
    #: request headers one connection may send (past it: 413 and the connection closed);
    #: with max_connections, this bounds what unfinished headers hold
    max_header_bytes: int = Field(64 * 1024, ge=4096)
    #: seconds an answer may wait for a client that does not read it (the transport's
    #: buffer full) before the connection is dropped
    write_timeout_s: float = Field(30.0, gt=0)
    #: JSON bodies: at most this many objects and values (counted on the raw bytes before
    #: parsing, so that no parse can hold the process for long)
    max_json_objects: int = Field(100_000, ge=100)
    max_json_values: int = Field(2_000_000, ge=1000)

    # --- planning ---------------------------------------------------------------------
    #: planning budget when a request gives no timeout_ms, and the largest it may ask for (ms)
    default_timeout_ms: float = Field(10_000, gt=0)
    max_timeout_ms: float = Field(60_000, gt=0)
    #: planner threads for single plans, and as many again for bulk work (batch queries,
    #: cost-matrix rows); default: the machine's cores
    planner_concurrency: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1)
    #: requests allowed to wait for a planner thread before OVERLOADED (503)
    queue_limit: int = Field(32, ge=0)
    #: queries in one batch request
    max_batch_queries: int = Field(10_000, ge=1)
    #: sources x targets in one cost matrix
    max_cost_pairs: int = Field(250_000, ge=1)
    #: robots in one fleet request (TOO_MANY_ROBOTS, 413, past it)
    max_fleet_robots: int = Field(1000, ge=1)
    #: asynchronous jobs one replica keeps (running, queued and finished), and how long a
    #: finished one is kept (seconds); jobs run this many at a time
    max_jobs: int = Field(64, ge=1)
    job_ttl_s: float = Field(3600.0, gt=0)
    job_workers: int = Field(1, ge=1)
    #: fleet sessions (``/v1/fleets``): how many live at once, robots in one, errands one
    #: holds open (waiting or assigned), how long an idle one lives (seconds), and the
    #: bytes of one session's distance tables
    max_fleets: int = Field(8, ge=1)
    max_session_robots: int = Field(10_000, ge=1)
    max_session_errands: int = Field(20_000, ge=1)
    fleet_idle_s: float = Field(3600.0, gt=0)
    fleet_table_bytes: int = Field(1024 * MIB, ge=MIB)
    #: event streams (``/v1/fleets/{id}/events``) this replica serves at once
    max_event_streams: int = Field(64, ge=1)
    #: the share of the fleet sessions, the jobs and the event streams one API key may
    #: hold (app/shares.py), so that one client cannot lock the others out
    key_share: float = Field(0.5, gt=0, le=1)
    #: path points (waypoints and cell paths, over all results) in one answer (~25 bytes
    #: each in JSON); longer paths can be asked for with compress_path
    max_answer_points: int = Field(100_000, ge=1000)

    # --- memory and storage -----------------------------------------------------------
    #: parsed maps kept in memory with their search arrays, in bytes
    map_cache_bytes: int = Field(512 * MIB, ge=0)
    #: idle search workspaces kept for reuse (16 bytes a cell each), in bytes
    workspace_pool_bytes: int = Field(256 * MIB, ge=0)
    #: images decoded at once (each needs a few bytes per pixel while it decodes)
    max_concurrent_decodes: int = Field(2, ge=1)
    #: stored maps: how many, and how many bytes on disk (past either: 507 QUOTA_EXCEEDED)
    max_stored_maps: int = Field(1000, ge=1)
    max_stored_bytes: int = Field(2048 * MIB, ge=1024)

    #: allowed CORS origins (JSON list); empty = CORS closed
    cors_origins: list[str] = []
    #: compile and warm the kernels at startup (readyz waits for the grid kernels)
    warm_up: bool = True
    #: one JSON line per request on stdout (the ``planner.access`` logger)
    access_log: bool = True

    @field_validator("api_key")
    @classmethod
    def _key_not_empty(cls, v: str | None) -> str | None:
        if v is not None and not v.strip():
            raise ValueError("PLANNER_API_KEY is set but empty: unset it to leave the "
                             "service open, or give a key")
        return v
