"""Fleet sessions in the service: where they are stored, with their leases
(:mod:`.store`), and the planners this replica keeps for them. What a session is and does
is the library's (:class:`planner_core.fleet.session.FleetSession`)."""
from __future__ import annotations

from planner_core.fleet.lifelong import SessionPlanners

from .store import LocalSessions, RedisSessions, session_store


class Fleets:
    """One app's sessions and the planners this replica keeps for them."""

    def __init__(self, backend, max_sessions: int, idle_s: float, table_bytes: int):
        self.sessions: LocalSessions | RedisSessions = session_store(backend, max_sessions,
                                                                     idle_s)
        self.planners = SessionPlanners(max_sessions, table_bytes, idle_s)


__all__ = ["Fleets"]
