"""An app's resources, made when its lifespan starts and closed when it ends: the map
store and its backend, the planner threads, the job threads, the workspace pool, the
warm-up, the fleet sessions and the operation runner."""
from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial

from planner_core.search.workspace import WorkspacePool, bind

from .budgets import TimeBudget
from .fleet_sessions import Fleets
from .jobs import JobStore
from .metrics import ServiceMetrics
from .operations import JOBS, Context
from .operations.runner import Runner
from .scheduler import Scheduler
from .settings import Settings
from .sources import MapResolver
from .store import MapStore, backend_for
from .warmup import Warmup

log = logging.getLogger("planner")


@dataclass
class Services:
    settings: Settings
    metrics: ServiceMetrics
    store: MapStore
    scheduler: Scheduler
    warmup: Warmup
    maps: MapResolver
    workspaces: WorkspacePool
    jobs: JobStore
    runner: Runner
    fleets: Fleets

    @classmethod
    def open(cls, settings: Settings, metrics: ServiceMetrics) -> "Services":
        """Make every resource (threads start with their first task)."""
        log.info("stored maps in %s", settings.data_dir.resolve() if settings.store_url is None
                 else settings.store_url.split("@")[-1])
        if settings.api_key is None:
            log.warning("PLANNER_API_KEY is not set: the service is open to every client")
        workspaces = WorkspacePool(settings.workspace_pool_bytes)
        on_thread = partial(bind, workspaces)
        store = MapStore(settings.data_dir, [settings.maps_dir, *settings.extra_maps_dirs],
                         settings.map_cache_bytes, settings.max_cells, settings.max_stored_maps,
                         settings.max_stored_bytes,
                         backend=backend_for(settings.store_url, settings.data_dir),
                         keep_versions=settings.map_versions_kept,
                         max_age_s=settings.map_version_max_age_s, thread_init=on_thread,
                         edit_timeout_s=settings.max_timeout_ms / 1000.0)
        scheduler = Scheduler(settings.planner_concurrency, settings.queue_limit, on_thread)
        metrics.watch(store, scheduler)
        svc = cls(settings, metrics, store, scheduler, Warmup(settings.warm_up),
                  MapResolver(store, settings), workspaces, None, None,  # type: ignore[arg-type]
                  Fleets(store.backend, settings.max_fleets, settings.fleet_idle_s,
                         settings.fleet_table_bytes))
        svc.jobs = JobStore(JOBS, svc.context, settings.max_jobs, settings.job_ttl_s,
                            settings.job_workers, on_thread)
        svc.runner = Runner(scheduler, svc.context, workspaces)
        svc.warmup.start()
        return svc

    def context(self, wants_png: bool = False, caller: str | None = None) -> Context:
        """A handler's context: rows go to the bulk threads."""
        return Context(self.settings, self.store, self.maps, self.metrics, self.warmup,
                       TimeBudget(self.settings.default_timeout_ms), self.scheduler.bulk.map,
                       self.jobs, wants_png, caller, self.fleets)

    def close(self) -> None:
        """Cancel the jobs, let the threads finish what is queued, close the store and its
        backend."""
        self.jobs.close()
        self.scheduler.close()
        self.store.close()
        self.metrics.unwatch()
        self.workspaces.clear()
