"""A fleet session's state: what a dispatcher's fleet is, step after step, as one JSON
document (so that any replica can take the next step from the shared store).

Robots are kept as parallel lists (ids, cells, headings, errands), and the document is
stored compressed (zlib level 1: a step's ids, actions and cells repeat), to stay small in
the shared store; the last answer is kept for the retry of a step, which returns it as it
was sent. Errands are kept by id with their cells, the index of the next cell to
visit, their status (``waiting``, ``assigned``, ``done``, ``failed``) and, once ended, the
step and the reason; at most as many ended errands as robots (and at least
:data:`KEEP_ENDED`) are kept, the oldest going first.
"""
from __future__ import annotations

import time
import zlib
from dataclasses import dataclass, field
from typing import Any

import orjson

#: ended (done or failed) errands a session keeps for ``GET .../errands``: as many as
#: its robots, and at least this many
KEEP_ENDED = 100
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
    #: ids of ended errands, oldest first (bounded: see KEEP_ENDED)
    ended: list[str] = field(default_factory=list)
    #: cells a map edit blocked while a robot stood there, kept free until it leaves
    #: (``[x, y]``: it drives out; no other robot enters them)
    kept: list[list[int]] = field(default_factory=list)
    #: VDA 5050 orders per step (:mod:`.orders`): the header fields, None without
    vda: dict[str, Any] | None = None
    #: per robot, its order's last base node: ``[x, y, heading, node number, order
    #: number, first step of the order]``
    base: list[list[int]] | None = None
    #: PIBT rollouts the planner compares per step (0: as many as half the budget allows;
    #: n > 0: exactly n, so that a step's answer depends only on the session's state)
    rollouts: int = 0
    #: bytes of the stored document this state was read from (0: not read)
    stored_bytes: int = field(default=0, compare=False)

    def dumps(self) -> bytes:
        d = {k: v for k, v in self.__dict__.items() if k not in ("last", "stored_bytes")}
        d["last"] = None if self.last is None else self.last.decode()
        return zlib.compress(orjson.dumps(d), 1)

    @classmethod
    def loads(cls, raw: bytes) -> "Session":
        d = orjson.loads(zlib.decompress(raw))
        last = d.pop("last")
        return cls(**d, last=None if last is None else last.encode(), stored_bytes=len(raw))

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
        keep = max(KEEP_ENDED, len(self.ids))
        if len(self.ended) > keep:
            for old in self.ended[:len(self.ended) - keep]:
                self.errands.pop(old, None)
            del self.ended[:len(self.ended) - keep]
