"""Fleet sessions in the service: where they are stored, with their leases
(:mod:`.store`), and the planners this replica keeps for them. What a session is and does
is the library's (:class:`planner_core.fleet.session.FleetSession`)."""
from __future__ import annotations

from planner_core.fleet.lifelong import SessionPlanners

from ..shares import Slots
from .events import SessionEvents
from .store import LocalSessions, RedisSessions, session_store

#: how often the event streams look for a new step, seconds
EVENTS_POLL_S = 0.05


class Fleets:
    """One app's sessions, the planners this replica keeps for them and its event
    streams' slots."""

    def __init__(self, backend, max_sessions: int, idle_s: float, table_bytes: int,
                 max_streams: int = 64, share: float = 1.0):
        self.sessions: LocalSessions | RedisSessions = session_store(backend, max_sessions,
                                                                     idle_s, share)
        self.planners = SessionPlanners(max_sessions, table_bytes, idle_s)
        self.streams = Slots(max_streams, share, "fleet event streams", "max_event_streams")
        self.events = SessionEvents(self.sessions, EVENTS_POLL_S)


__all__ = ["Fleets"]
