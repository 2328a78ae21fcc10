"""A typed Python client of the path-planning service (sync and async, on httpx).

>>> from planner_client import PlannerClient
>>> with PlannerClient("http://localhost:8000") as c:  # doctest: +SKIP
...     res = c.plan(map_id="paper-maze-60", start=(1, 1), goal=(57, 57), algorithm="astar")
...     res["path"][0], res["metrics"]["optimal"]
({'x': 1, 'y': 1}, True)

Every endpoint has a method; answers are the service's JSON (typed as :mod:`.types`), PNG
endpoints return bytes. A non-2xx answer raises :class:`PlannerError` with the error's
``code``, ``details`` and the request id; ``503 OVERLOADED`` is retried after the server's
``Retry-After`` (up to ``retries`` times). A following session's dispatcher may run its
executor itself between steps (:class:`FollowExecutor`). Points are ``(x, y)`` tuples or ``{"x", "y"}``
dicts (``theta`` too, for a goal's heading); with ``frame="map"`` they are metres.
"""
from .client import AsyncPlannerClient, PlannerClient, PlannerError
from .execution import FollowExecutor

__all__ = ["AsyncPlannerClient", "FollowExecutor", "PlannerClient", "PlannerError"]
