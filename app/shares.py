"""Fair shares of the service's slots between API keys: one key may hold at most
``key_share`` of the fleet sessions, the jobs or the event streams (``PLANNER_KEY_SHARE``),
so that one client cannot lock every other out. Without API keys (no caller) the limit
is the whole."""
from __future__ import annotations

import threading
import weakref
from typing import Callable

from .errors import Overloaded


def per_key(total: int, share: float) -> int:
    """The slots one key may hold of ``total``."""
    return max(1, int(total * share))


def check_room(held: int, total: int, mine: int, share: float, caller: str | None,
               what: str, setting: str, retry_after: int = 60) -> None:
    """OVERLOADED when ``total`` slots of ``what`` are all held (``held``), or the
    caller holds its share (``mine``)."""
    if held >= total:
        raise Overloaded(f"this service holds {total} {what}, as many as it may",
                         {setting: total}, retry_after=retry_after)
    if caller is not None and mine >= per_key(total, share):
        raise Overloaded(f"this API key holds {mine} of the {total} {what}, its share "
                         f"({share:g}): end one first",
                         {setting: total, "key_share": share,
                          "key_max": per_key(total, share)}, retry_after=retry_after)


class Slots:
    """Slots held for as long as something lives (an event stream): ``take(caller,
    holder)`` takes one until ``release()`` is called or ``holder`` is collected."""

    def __init__(self, total: int, share: float, what: str, setting: str):
        self.total, self.share, self.what, self.setting = total, share, what, setting
        self._held: dict[str | None, int] = {}
        self._lock = threading.Lock()

    def take(self, caller: str | None, holder: object) -> Callable[[], None]:
        with self._lock:
            check_room(sum(self._held.values()), self.total, self._held.get(caller, 0),
                       self.share, caller, self.what, self.setting, retry_after=5)
            self._held[caller] = self._held.get(caller, 0) + 1
        return weakref.finalize(holder, self._release, caller)

    def _release(self, caller: str | None) -> None:
        with self._lock:
            self._held[caller] -= 1
            if not self._held[caller]:
                del self._held[caller]
