"""Where fleet sessions live: in this process (no shared store), or in Redis with the map
store (``PLANNER_STORE_URL=redis://...``), where every replica sees them.

A session is stored as named parts (bytes), so that a cheap question reads a small part:
``state`` (what :meth:`planner_core.fleet.session.FleetSession.dumps` writes), ``head``
(its step counter and size, read before a step's body is parsed or its state decoded) and
``event`` (its last step's event, which every event stream sends without decoding the
state); the store also keeps each session's owner (the API key) and revision.

A following session (:mod:`planner_core.fleet.session_execution`) has one more part,
``exec``, with its own revision: a progress call reads and writes only it (by
compare-and-set, without the lease), so it goes on while a step plans; the step then
writes its parts and ``exec`` at once, checking both revisions (:class:`ExecChanged` when a
progress call came between: the step stages its window on the newer ``exec`` and writes
again).

A change to a session (a step, errands added) holds the session's lease while it works:
one change at a time, whichever replica makes it. A step that finds the lease taken is
refused (STEP_CONFLICT, 409); errands wait for it, up to a few seconds. A change is
written by compare-and-set on the revision, so a replica that lost its lease (it stalled
past it, or was killed) never writes over the change made after it: its change is either
applied whole or not at all. Sessions expire after ``idle_s`` without a change (Redis
expires the key; here, a sweep on each call). One API key holds at most its share of the
sessions (:mod:`app.shares`).
"""
from __future__ import annotations

import threading
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Iterator

import redis

from planner_core.errors import StepConflict

from ..errors import ApiError, StoreUnavailable
from ..shares import check_room

Parts = dict[str, bytes]


class UnknownFleet(ApiError):
    code = "UNKNOWN_FLEET"


class LeaseLost(Exception):
    """The session changed under a change that held an expired lease: nothing written."""


class ExecChanged(Exception):
    """A progress call changed the session's ``exec`` part since it was read: nothing
    written."""


def unknown_fleet(fid: str) -> UnknownFleet:
    return UnknownFleet("no fleet session with this id (it may have expired)",
                        {"fleet_id": str(fid)[:100]})


def in_flight(fid: str) -> StepConflict:
    return StepConflict("another change of this session is in flight",
                        {"fleet_id": fid, "reason": "in_flight"})


def _room(held: list[str], owner: str | None, max_sessions: int, share: float) -> None:
    """OVERLOADED when the sessions (their owners ``held``) leave none for ``owner``."""
    check_room(len(held), max_sessions, held.count(owner or ""), share, owner,
               "fleet sessions", "max_fleets")


@dataclass
class _Record:
    rev: int
    parts: Parts
    owner: str
    at: float = field(default_factory=time.monotonic)
    lease: threading.Lock = field(default_factory=threading.Lock)


class LocalSessions:
    """Sessions in this process's memory."""

    def __init__(self, max_sessions: int, idle_s: float, share: float = 1.0):
        self.max_sessions, self.idle_s, self.share = max_sessions, idle_s, share
        self._items: dict[str, _Record] = {}
        self._lock = threading.Lock()

    def _sweep(self) -> None:
        now = time.monotonic()
        for fid in [f for f, r in self._items.items() if now - r.at > self.idle_s]:
            del self._items[fid]

    def _record(self, fid: str) -> _Record:
        with self._lock:
            self._sweep()
            item = self._items.get(fid)
        if item is None:
            raise unknown_fleet(fid)
        return item

    def create(self, fid: str, parts: Parts, owner: str | None) -> None:
        with self._lock:
            self._sweep()
            _room([r.owner for r in self._items.values()], owner, self.max_sessions,
                  self.share)
            self._items[fid] = _Record(1, dict(parts), owner or "")

    def get(self, fid: str, *names: str) -> tuple[int, list[bytes | None]]:
        """The revision and the parts ``names`` ("owner": the owner, "" for none)."""
        r = self._record(fid)
        return r.rev, [r.owner.encode() if n == "owner" else r.parts.get(n) for n in names]

    def rev(self, fid: str) -> int:
        return self._record(fid).rev

    def heads(self, owner: str | None) -> dict[str, bytes]:
        """The ``head`` part of each live session of ``owner``, by id."""
        with self._lock:
            self._sweep()
            return {f: r.parts["head"] for f, r in self._items.items()
                    if r.owner == (owner or "") and "head" in r.parts}

    def leased(self, fid: str) -> bool:
        """A change of the session is in flight."""
        return self._record(fid).lease.locked()

    def delete(self, fid: str) -> None:
        with self._lock:
            if self._items.pop(fid, None) is None:
                raise unknown_fleet(fid)

    @contextmanager
    def lease(self, fid: str, seconds: float, wait_s: float) -> Iterator[None]:
        lock = self._record(fid).lease
        if not (lock.acquire(timeout=wait_s) if wait_s > 0 else lock.acquire(blocking=False)):
            raise in_flight(fid)
        try:
            yield
        finally:
            lock.release()

    def write(self, fid: str, parts: Parts, rev: int, xrev: int | None = None) -> int:
        """Write ``parts`` if the session is at revision ``rev`` (else LeaseLost) and,
        with ``xrev``, its ``exec`` at that revision (else ExecChanged)."""
        with self._lock:
            item = self._items.get(fid)
            if item is None:
                raise unknown_fleet(fid)
            if item.rev != rev:
                raise LeaseLost()
            if xrev is not None:
                if int(item.parts.get("xrev", b"0")) != xrev:
                    raise ExecChanged()
                parts = {**parts, "xrev": b"%d" % (xrev + 1)}
            item.rev, item.at = rev + 1, time.monotonic()
            item.parts.update(parts)
        return rev + 1

    def write_exec(self, fid: str, value: bytes, xrev: int) -> int:
        """Write the ``exec`` part if it is at revision ``xrev`` (else ExecChanged)."""
        with self._lock:
            item = self._items.get(fid)
            if item is None:
                raise unknown_fleet(fid)
            if int(item.parts.get("xrev", b"0")) != xrev:
                raise ExecChanged()
            item.parts.update({"exec": value, "xrev": b"%d" % (xrev + 1)})
            item.at = time.monotonic()
        return xrev + 1


_WRITE = """
local rev = redis.call('HGET', KEYS[1], 'rev')
if not rev then return -1 end
if tonumber(rev) ~= tonumber(ARGV[1]) then return 0 end
if ARGV[3] ~= '' then
  if tonumber(redis.call('HGET', KEYS[1], 'xrev') or '0') ~= tonumber(ARGV[3]) then
    return -2
  end
  redis.call('HSET', KEYS[1], 'xrev', ARGV[3] + 1)
end
redis.call('HSET', KEYS[1], 'rev', ARGV[1] + 1, unpack(ARGV, 4))
redis.call('PEXPIRE', KEYS[1], ARGV[2])
return 1
"""
_WRITE_EXEC = """
if redis.call('EXISTS', KEYS[1]) == 0 then return -1 end
if tonumber(redis.call('HGET', KEYS[1], 'xrev') or '0') ~= tonumber(ARGV[1]) then
  return 0
end
redis.call('HSET', KEYS[1], 'xrev', ARGV[1] + 1, 'exec', ARGV[3])
redis.call('PEXPIRE', KEYS[1], ARGV[2])
return 1
"""
_RELEASE = """
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
"""


class RedisSessions:
    """Sessions in Redis: ``planner:f:<id>`` a hash (``rev``, ``owner`` and the parts)
    that expires when idle, ``planner:f:<id>:lease`` the lease (a token, with a TTL),
    ``planner:f`` the set of ids (for the counts)."""

    def __init__(self, r: redis.Redis, max_sessions: int, idle_s: float,
                 share: float = 1.0):
        self.r, self.max_sessions, self.idle_s, self.share = r, max_sessions, idle_s, share
        self._write = r.register_script(_WRITE)
        self._write_exec = r.register_script(_WRITE_EXEC)
        self._release = r.register_script(_RELEASE)

    @staticmethod
    def _key(fid: str) -> str:
        return "planner:f:" + fid

    def _call(self, fn, *args, **kw):
        try:
            return fn(*args, **kw)
        except redis.RedisError as e:
            raise StoreUnavailable("the shared store (Redis) cannot be reached",
                                   {"reason": type(e).__name__}) from None

    def create(self, fid: str, parts: Parts, owner: str | None) -> None:
        ids = [f.decode() for f in self._call(self.r.smembers, "planner:f")]
        pipe = self.r.pipeline()
        for f in ids:
            pipe.hget(self._key(f), "owner")
        owners = self._call(pipe.execute) if ids else []
        live = [(f, o.decode()) for f, o in zip(ids, owners) if o is not None]
        _room([o for _, o in live], owner, self.max_sessions, self.share)
        pipe = self.r.pipeline()
        pipe.delete("planner:f")
        pipe.sadd("planner:f", fid, *[f for f, _ in live])
        pipe.hset(self._key(fid), mapping={"rev": 1, "owner": owner or "", **parts})
        pipe.pexpire(self._key(fid), int(self.idle_s * 1000))
        self._call(pipe.execute)

    def get(self, fid: str, *names: str) -> tuple[int, list[bytes | None]]:
        """The revision and the parts ``names`` ("owner": the owner, "" for none)."""
        rev, *parts = self._call(self.r.hmget, self._key(fid), "rev", *names)
        if rev is None:
            raise unknown_fleet(fid)
        return int(rev), parts

    def rev(self, fid: str) -> int:
        return self.get(fid)[0]

    def heads(self, owner: str | None) -> dict[str, bytes]:
        """The ``head`` part of each live session of ``owner``, by id."""
        ids = [f.decode() for f in self._call(self.r.smembers, "planner:f")]
        pipe = self.r.pipeline()
        for f in ids:
            pipe.hmget(self._key(f), "owner", "head")
        rows = self._call(pipe.execute) if ids else []
        return {f: head for f, (o, head) in zip(ids, rows)
                if o is not None and head is not None and o.decode() == (owner or "")}

    def leased(self, fid: str) -> bool:
        """A change of the session is in flight."""
        return bool(self._call(self.r.exists, self._key(fid) + ":lease"))

    def delete(self, fid: str) -> None:
        if not self._call(self.r.delete, self._key(fid)):
            raise unknown_fleet(fid)
        self._call(self.r.srem, "planner:f", fid)

    @contextmanager
    def lease(self, fid: str, seconds: float, wait_s: float) -> Iterator[None]:
        token = uuid.uuid4().hex
        key = self._key(fid) + ":lease"
        until = time.monotonic() + wait_s
        while not self._call(self.r.set, key, token, nx=True, px=max(1, int(seconds * 1000))):
            if time.monotonic() >= until:
                raise in_flight(fid)
            time.sleep(0.005)
        try:
            yield
        finally:
            self._call(self._release, keys=[key], args=[token])

    def write(self, fid: str, parts: Parts, rev: int, xrev: int | None = None) -> int:
        """As :meth:`LocalSessions.write`, in one script."""
        pairs = [x for name, value in parts.items() for x in (name, value)]
        done = self._call(self._write, keys=[self._key(fid)],
                          args=[rev, int(self.idle_s * 1000),
                                "" if xrev is None else xrev, *pairs])
        if done == -1:
            raise unknown_fleet(fid)
        if done == 0:
            raise LeaseLost()
        if done == -2:
            raise ExecChanged()
        return rev + 1

    def write_exec(self, fid: str, value: bytes, xrev: int) -> int:
        """As :meth:`LocalSessions.write_exec`, in one script."""
        done = self._call(self._write_exec, keys=[self._key(fid)],
                          args=[xrev, int(self.idle_s * 1000), value])
        if done == -1:
            raise unknown_fleet(fid)
        if done == 0:
            raise ExecChanged()
        return xrev + 1


def session_store(backend, max_sessions: int, idle_s: float, share: float = 1.0):
    """The sessions beside a map store's backend: in its Redis, or in this process."""
    r = getattr(backend, "r", None)
    if isinstance(r, redis.Redis):
        return RedisSessions(r, max_sessions, idle_s, share)
    return LocalSessions(max_sessions, idle_s, share)
