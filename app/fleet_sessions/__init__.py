"""Fleet sessions: a live fleet a dispatcher steps all day (``/v1/fleets``). The state
(:mod:`.state`) lives in the session store (:mod:`.store`); what a step does is
:mod:`.stepping`."""
from __future__ import annotations

from planner_core.grid import Grid

from .state import Session
from .stepping import Runtime, Runtimes
from .store import session_store


class Fleets:
    """One app's sessions and the planners this replica keeps for them."""

    def __init__(self, backend, max_sessions: int, idle_s: float, table_bytes: int):
        self.sessions = session_store(backend, max_sessions, idle_s)
        self.runtimes = Runtimes(max_sessions, table_bytes)

    def runtime(self, s: Session, grid: Grid) -> Runtime:
        """The planner of session ``s`` on its map version (made on first use here)."""
        return self.runtimes.get(s.id, s.map_version, grid, s.model, s.window, len(s.ids),
                                 tuple(map(tuple, s.kept)), s.rollouts)


__all__ = ["Fleets"]
