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
from .operations.base import Resources
from .operations.runner import Executor, Runner
from .scheduler import Scheduler
from .settings import Settings
from .sources import MapResolver
from .store import MapStore, backend_for
from .warmup import Warmup

log = logging.getLogger("planner")


@dataclass(frozen=True)
class Services:
    resources: Resources
    scheduler: Scheduler
    workspaces: WorkspacePool
    jobs: JobStore
    runner: Runner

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
        execute = Executor(workspaces)

        def context(wants_png: bool = False, caller: str | None = None) -> Context:
            """A handler's context: rows go to the bulk threads."""
            return Context(resources, TimeBudget(settings.default_timeout_ms),
                           scheduler.bulk.map, caller, wants_png)

        jobs = JobStore(JOBS, execute, context, settings.max_jobs, settings.job_ttl_s,
                        settings.job_workers, on_thread, settings.key_share)
        resources = Resources(settings, store, MapResolver(store, settings), metrics,
                              Warmup(settings.warm_up),
                              Fleets(store.backend, settings.max_fleets,
                                     settings.fleet_idle_s, settings.fleet_table_bytes,
                                     settings.max_event_streams, settings.key_share),
                              jobs)
        resources.warmup.start()
        return cls(resources, scheduler, workspaces, jobs, Runner(scheduler, context, execute))

    def close(self) -> None:
        """Cancel the jobs, let the threads finish what is queued, close the store and its
        backend."""
        self.resources.warmup.stop()
        self.jobs.close()
        self.scheduler.close()
        self.resources.store.close()
        self.resources.metrics.unwatch()
        self.workspaces.clear()
