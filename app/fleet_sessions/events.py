"""The latest step event of each session, as this replica's event streams read it: one
read of the store per session per poll interval, however many streams follow it (the
event itself is written by the step, so no stream decodes a session)."""
from __future__ import annotations

import threading
import time

import orjson

#: an entry not asked for in this long (seconds) is dropped
FORGET_S = 60.0


class SessionEvents:
    """``latest(fid)``: the last step taken and its event (None before the first)."""

    def __init__(self, sessions, poll_s: float):
        self.sessions, self.poll_s = sessions, poll_s
        #: fid -> (checked at, revision, step, event)
        self._seen: dict[str, tuple[float, int, int, bytes | None]] = {}
        self._lock = threading.Lock()

    def latest(self, fid: str) -> tuple[int, bytes | None]:
        """Raises UnknownFleet once the session is gone."""
        now = time.monotonic()
        with self._lock:
            item = self._seen.get(fid)
            for f in [f for f, v in self._seen.items() if now - v[0] > FORGET_S]:
                del self._seen[f]
        if item is not None and now - item[0] < self.poll_s:
            return item[2], item[3]
        try:
            rev = self.sessions.rev(fid)
            if item is not None and rev == item[1]:
                step, event = item[2], item[3]
            else:
                rev, (head, event) = self.sessions.get(fid, "head", "event")
                step = orjson.loads(head)["next_step"] - 1
        except Exception:
            with self._lock:
                self._seen.pop(fid, None)
            raise
        with self._lock:
            self._seen[fid] = (now, rev, step, event)
        return step, event
