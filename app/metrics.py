"""Prometheus metrics of one app, in base units (seconds, bytes): requests and their
latency, plans by algorithm and result, planning time and expansions, and — read at each
scrape — the map store, the map cache and the planner queues."""
from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.exposition import CONTENT_TYPE_LATEST

from planner_core import ALGORITHMS

SECOND_BUCKETS = (1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5,
                  1, 2.5, 10)
NODE_BUCKETS = (10, 100, 1e3, 1e4, 1e5, 1e6, 1e7)


class _StoreCollector:
    """Gauges and counters read from the map store and the scheduler at scrape time."""

    def __init__(self, store, scheduler):
        self.store, self.scheduler = store, scheduler

    def collect(self):
        s = self.store
        try:
            count, used = s.backend.usage()
        except Exception:       # the shared store is away: say nothing rather than fail
            count = used = None
        if count is not None:
            yield GaugeMetricFamily("planner_map_store_maps", "stored map contents (not "
                                    "bundled; every version's content counts)", value=count)
            yield GaugeMetricFamily("planner_map_store_bytes", "bytes of stored map contents",
                                    value=used)
        yield GaugeMetricFamily("planner_map_store_up", "1 when the map store is reachable",
                                value=1.0 if s.healthy() else 0.0)
        cache = s.cache_stats()
        yield GaugeMetricFamily("planner_map_cache_maps", "parsed maps in memory",
                                value=cache["maps"])
        yield GaugeMetricFamily("planner_map_cache_bytes", "bytes of parsed maps and their "
                                "search arrays in memory", value=cache["bytes"])
        yield CounterMetricFamily("planner_map_cache_hits", "map lookups served from memory",
                                  value=s.grids.hits)
        yield CounterMetricFamily("planner_map_cache_misses", "map lookups that decoded a map",
                                  value=s.grids.misses)
        q = GaugeMetricFamily("planner_queue_depth", "tasks waiting for a planner thread",
                              labels=["pool"])
        q.add_metric(["interactive"], self.scheduler.interactive.queued())
        q.add_metric(["bulk"], self.scheduler.bulk.queued())
        yield q


class ServiceMetrics:
    content_type = CONTENT_TYPE_LATEST

    def __init__(self):
        self.registry = r = CollectorRegistry()
        self.requests = Counter("planner_http_requests_total", "HTTP requests",
                                ["method", "route", "status"], registry=r)
        self.latency = Histogram("planner_http_request_duration_seconds", "HTTP latency",
                                 ["method", "route"], registry=r, buckets=SECOND_BUCKETS)
        self.plans = Counter("planner_plans_total", "planning calls by result",
                             ["algorithm", "result"], registry=r)
        self.planning = Histogram("planner_planning_duration_seconds", "planning time",
                                  ["algorithm"], registry=r, buckets=SECOND_BUCKETS)
        self.expanded = Histogram("planner_expanded_nodes", "expanded nodes per plan",
                                  ["algorithm"], registry=r, buckets=NODE_BUCKETS)
        self.in_flight = Gauge("planner_requests_in_flight", "requests admitted to planning",
                               registry=r)
        self.rejected = Counter("planner_rejections_total", "503 OVERLOADED answers",
                                ["route"], registry=r)
        self.timeouts = Counter("planner_timeouts_total", "TIMEOUT answers (planning "
                                "budget spent)", ["route"], registry=r)
        self.loop_lag = Histogram("planner_event_loop_lag_seconds", "how late a 50 ms timer "
                                  "of the event loop fires (saturation of the loop)",
                                  registry=r, buckets=SECOND_BUCKETS)
        self._collector: _StoreCollector | None = None

    def watch(self, store, scheduler) -> None:
        """Report the map store's and the scheduler's state at scrape time (an app's
        lifespan: :meth:`unwatch` at its end)."""
        self.unwatch()
        self._collector = _StoreCollector(store, scheduler)
        self.registry.register(self._collector)

    def unwatch(self) -> None:
        if self._collector is not None:
            self.registry.unregister(self._collector)
            self._collector = None

    def plan_done(self, res) -> None:
        self.plans.labels(res.algorithm, "ok").inc()
        self.planning.labels(res.algorithm).observe(res.metrics.planning_time_ms / 1000.0)
        self.expanded.labels(res.algorithm).observe(res.metrics.expanded_nodes)

    def plan_failed(self, algorithm: str, code: str) -> None:
        label = algorithm if algorithm in ALGORITHMS else "unknown"
        self.plans.labels(label, code).inc()

    def answered(self, route: str, status: int, code: str | None) -> None:
        """Count an answer by route; 503s and TIMEOUTs also on their own counters."""
        if status == 503:
            self.rejected.labels(route).inc()
        elif code == "TIMEOUT":
            self.timeouts.labels(route).inc()

    async def watch_loop(self, every: float = 0.05) -> None:
        """Observe the event loop's lag until cancelled."""
        import asyncio
        loop = asyncio.get_running_loop()
        while True:
            t = loop.time()
            await asyncio.sleep(every)
            self.loop_lag.observe(max(0.0, loop.time() - t - every))

    def export(self) -> bytes:
        return generate_latest(self.registry)
