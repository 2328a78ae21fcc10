"""The executor of a following fleet session, run by the dispatcher itself between steps.

A session made with ``follow`` answers each robot's staged actions (``actions``, the
first numbered ``first``) and what each of its moves waits for (``after``: the action
``action`` may start once robot ``robot`` has finished ``done`` actions). From the last
step's answer and the robots' own counts of finished actions, :class:`FollowExecutor`
answers GO or STOP per robot exactly as ``POST /v1/fleets/{id}/progress`` would, without a
call. Report the counts to the service (one progress call) before each step, so that it
stages the next window where the robots are.

>>> ex = FollowExecutor()
>>> ex.take({"robots": [
...     {"id": "a", "actions": ["F"], "first": 0, "after": []},
...     {"id": "b", "actions": ["F"], "first": 0,
...      "after": [{"action": 0, "robot": "a", "done": 1}]}]})
>>> ex.go()
{'a': True, 'b': False}
>>> ex.report({"a": 1})
>>> ex.go()
{'a': False, 'b': True}
"""
from __future__ import annotations

from typing import Any, Mapping


class FollowExecutor:
    """GO or STOP per robot from a following session's step answers (:meth:`take`) and
    the robots' finished actions (:meth:`report`: counts since the session began)."""

    def __init__(self) -> None:
        self.done: dict[str, int] = {}
        self._first: dict[str, int] = {}
        self._actions: dict[str, list[str]] = {}
        self._after: dict[tuple[str, int], list[tuple[str, int | None]]] = {}

    def take(self, answer: Mapping[str, Any]) -> None:
        """A step's answer: each robot's staged actions and what they wait for replace
        what the last step staged."""
        self._after = {}
        for r in answer["robots"]:
            rid = r["id"]
            self._first[rid], self._actions[rid] = r["first"], list(r["actions"])
            self.done[rid] = max(self.done.get(rid, 0), r["first"])
            for dep in r.get("after", ()):
                self._after.setdefault((rid, dep["action"]), []).append(
                    (dep["robot"], dep["done"]))

    def report(self, done: Mapping[str, int]) -> None:
        """Robots' actions finished since the session began (a lower count than one
        known changes nothing)."""
        for rid, d in done.items():
            self.done[rid] = max(self.done.get(rid, 0), int(d))

    def action(self, robot: str) -> str | None:
        """The robot's next staged action (None: none staged)."""
        k = self.done.get(robot, 0) - self._first.get(robot, 0)
        acts = self._actions.get(robot, [])
        return acts[k] if 0 <= k < len(acts) else None

    def go(self) -> dict[str, bool]:
        """Per robot: True (start, or go on with, its next action) or False (wait)."""
        out = {}
        for rid in self._actions:
            n = self.done.get(rid, 0)
            out[rid] = self.action(rid) is not None and all(
                d is not None and self.done.get(p, 0) >= d
                for p, d in self._after.get((rid, n), ()))
        return out
