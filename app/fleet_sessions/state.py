"""A fleet session's state: what a dispatcher's fleet is, step after step, as one JSON
document (so that any replica can take the next step from the shared store).

Robots are kept as parallel lists (ids, cells, headings, errands) to stay small: a robot
costs ~60 bytes of state plus its part of the last answer (the retry of a step returns it
as it was sent). Errands are kept by id with their cells, the index of the next cell to
visit, their status (``waiting``, ``assigned``, ``done``, ``failed``) and, once ended, the
step and the reason; at most :data:`KEEP_ENDED` ended errands are kept (the oldest go
first).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import orjson

#: ended (done or failed) errands a session keeps for ``GET .../errands``
KEEP_ENDED = 10_000
#: what an errand may be
STATUSES = ("waiting", "assigned", "done", "failed")


@dataclass
class Session:
    """One fleet session. ``map_ref`` is the map as the session was created on (a name
    follows the name's edits; ``name@3``, a bundled map or a content id does not);
    ``map_version`` the version it plans on now. ``step`` is the next step to plan;
    ``last`` the answer of step ``step - 1`` (JSON bytes), for a retry."""
    id: str
    map_ref: str
    map_version: str
    model: str
    window: int
    step_ms: float
    assigner: str
    ids: list[str]
    cells: list[list[int]]
    heads: list[int]
    errand: list[str | None]
    errands: dict[str, dict[str, Any]] = field(default_factory=dict)
    step: int = 0
    finished: int = 0
    failed: int = 0
    created_at: float = field(default_factory=time.time)
    touched_at: float = field(default_factory=time.time)
    owner: str | None = None
    last: bytes | None = None
    #: ids of ended errands, oldest first (bounded by KEEP_ENDED)
    ended: list[str] = field(default_factory=list)

    def dumps(self) -> bytes:
        d = {k: v for k, v in self.__dict__.items() if k != "last"}
        d["last"] = None if self.last is None else self.last.decode()
        return orjson.dumps(d)

    @classmethod
    def loads(cls, raw: bytes) -> "Session":
        d = orjson.loads(raw)
        last = d.pop("last")
        return cls(**d, last=None if last is None else last.encode())

    def counts(self) -> dict[str, int]:
        waiting = sum(1 for e in self.errands.values() if e["status"] == "waiting")
        assigned = sum(1 for e in self.errands.values() if e["status"] == "assigned")
        return {"robots": len(self.ids), "waiting": waiting, "assigned": assigned,
                "done": self.finished, "failed": self.failed}

    def end(self, eid: str, status: str, reason: str | None = None) -> None:
        """Errand ``eid`` ends (done or failed) at this step; its robot is freed."""
        e = self.errands[eid]
        if e["status"] == "assigned" and eid in self.errand:
            self.errand[self.errand.index(eid)] = None
        e["status"], e["step"] = status, self.step
        if reason:
            e["reason"] = reason
        if status == "done":
            self.finished += 1
        else:
            self.failed += 1
        self.ended.append(eid)
        while len(self.ended) > KEEP_ENDED:
            self.errands.pop(self.ended.pop(0), None)
