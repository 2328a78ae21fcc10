"""Prometheus metrics of one app: requests, latency, planning time and expansions."""
from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client.exposition import CONTENT_TYPE_LATEST

from planner_core import ALGORITHMS

MS_BUCKETS = (0.1, 0.25, 0.5, 1, 2.5, 5, 10, 25, 50, 100, 250, 500, 1000, 2500, 10000)
NODE_BUCKETS = (10, 100, 1e3, 1e4, 1e5, 1e6, 1e7)


class ServiceMetrics:
    content_type = CONTENT_TYPE_LATEST

    def __init__(self):
        self.registry = r = CollectorRegistry()
        self.requests = Counter("planner_http_requests_total", "HTTP requests",
                                ["method", "route", "status"], registry=r)
        self.latency = Histogram("planner_http_request_duration_seconds", "HTTP latency",
                                 ["method", "route"], registry=r,
                                 buckets=tuple(b / 1000 for b in MS_BUCKETS))
        self.plans = Counter("planner_plans_total", "planning calls by result",
                             ["algorithm", "result"], registry=r)
        self.planning_ms = Histogram("planner_planning_time_ms", "planning time (ms)",
                                     ["algorithm"], registry=r, buckets=MS_BUCKETS)
        self.expanded = Histogram("planner_expanded_nodes", "expanded nodes per plan",
                                  ["algorithm"], registry=r, buckets=NODE_BUCKETS)
        self.in_flight = Gauge("planner_requests_in_flight", "requests admitted to planning",
                               registry=r)

    def plan_done(self, res) -> None:
        self.plans.labels(res.algorithm, "ok").inc()
        self.planning_ms.labels(res.algorithm).observe(res.metrics.planning_time_ms)
        self.expanded.labels(res.algorithm).observe(res.metrics.expanded_nodes)

    def plan_failed(self, algorithm: str, code: str) -> None:
        label = algorithm if algorithm in ALGORITHMS else "unknown"
        self.plans.labels(label, code).inc()

    def export(self) -> bytes:
        return generate_latest(self.registry)
