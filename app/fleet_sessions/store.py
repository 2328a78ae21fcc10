"""Where fleet sessions live, as their stored state (bytes: what
:meth:`planner_core.fleet.session.FleetSession.dumps` writes): in this process (no shared
store), or in Redis with the map store (``PLANNER_STORE_URL=redis://...``), where every
replica sees them.

A change to a session (a step, errands added) holds the session's lease while it works:
one change at a time, whichever replica makes it. A step that finds the lease taken is
refused (STEP_CONFLICT, 409); errands wait for it, up to a few seconds. A change is
written by compare-and-set on the session's revision, so a replica that lost its lease
(it stalled past it, or was killed) never writes over the change made after it: its
change is either applied whole or not at all. Sessions expire after ``idle_s`` without a
change (Redis expires the key; here, a sweep on each call).
"""
from __future__ import annotations

import threading
import time
import uuid
from contextlib import contextmanager
from typing import Iterator

import redis

from planner_core.errors import StepConflict

from ..errors import ApiError, Overloaded, StoreUnavailable


class UnknownFleet(ApiError):
    code = "UNKNOWN_FLEET"


class LeaseLost(Exception):
    """The session changed under a change that held an expired lease: nothing written."""


def unknown_fleet(fid: str) -> UnknownFleet:
    return UnknownFleet("no fleet session with this id (it may have expired)",
                        {"fleet_id": str(fid)[:100]})


class LocalSessions:
    """Sessions in this process's memory."""

    def __init__(self, max_sessions: int, idle_s: float):
        self.max_sessions, self.idle_s = max_sessions, idle_s
        self._items: dict[str, tuple[int, bytes, float]] = {}    # id -> (rev, state, at)
        self._leases: dict[str, threading.Lock] = {}
        self._lock = threading.Lock()

    def _sweep(self) -> None:
        now = time.monotonic()
        for fid in [f for f, (_, _, at) in self._items.items() if now - at > self.idle_s]:
            del self._items[fid]
            self._leases.pop(fid, None)

    def create(self, fid: str, state: bytes) -> None:
        with self._lock:
            self._sweep()
            if len(self._items) >= self.max_sessions:
                raise Overloaded(f"this service holds {self.max_sessions} fleet sessions, "
                                 "as many as it may: delete one first",
                                 {"max_fleets": self.max_sessions}, retry_after=60)
            self._items[fid] = (1, state, time.monotonic())
            self._leases[fid] = threading.Lock()

    def get(self, fid: str) -> tuple[int, bytes]:
        with self._lock:
            self._sweep()
            item = self._items.get(fid)
        if item is None:
            raise unknown_fleet(fid)
        return item[0], item[1]

    def rev(self, fid: str) -> int:
        """The session's revision (cheaper than :meth:`get`: nothing decoded)."""
        with self._lock:
            item = self._items.get(fid)
        if item is None:
            raise unknown_fleet(fid)
        return item[0]

    def delete(self, fid: str) -> None:
        with self._lock:
            if self._items.pop(fid, None) is None:
                raise unknown_fleet(fid)
            self._leases.pop(fid, None)

    @contextmanager
    def lease(self, fid: str, seconds: float, wait_s: float) -> Iterator[None]:
        with self._lock:
            lock = self._leases.get(fid)
        if lock is None:
            raise unknown_fleet(fid)
        got = lock.acquire(timeout=wait_s) if wait_s > 0 else lock.acquire(blocking=False)
        if not got:
            raise StepConflict("another change of this session is in flight",
                               {"fleet_id": fid, "reason": "in_flight"})
        try:
            yield
        finally:
            lock.release()

    def write(self, fid: str, state: bytes, rev: int) -> int:
        with self._lock:
            item = self._items.get(fid)
            if item is None:
                raise unknown_fleet(fid)
            if item[0] != rev:
                raise LeaseLost()
            self._items[fid] = (rev + 1, state, time.monotonic())
        return rev + 1


_WRITE = """
local rev = redis.call('HGET', KEYS[1], 'rev')
if not rev then return -1 end
if tonumber(rev) ~= tonumber(ARGV[1]) then return 0 end
redis.call('HSET', KEYS[1], 'rev', ARGV[1] + 1, 'state', ARGV[2])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
return 1
"""
_RELEASE = """
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
"""


class RedisSessions:
    """Sessions in Redis: ``planner:f:<id>`` a hash (``rev``, ``state``) that expires
    when idle, ``planner:f:<id>:lease`` the lease (a token, with a TTL), ``planner:f``
    the set of ids (for the count)."""

    def __init__(self, r: redis.Redis, max_sessions: int, idle_s: float):
        self.r, self.max_sessions, self.idle_s = r, max_sessions, idle_s
        self._write = r.register_script(_WRITE)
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

    def create(self, fid: str, state: bytes) -> None:
        live = [f for f in self._call(self.r.smembers, "planner:f")
                if self._call(self.r.exists, self._key(f.decode()))]
        if len(live) >= self.max_sessions:
            raise Overloaded(f"the shared store holds {self.max_sessions} fleet sessions, "
                             "as many as it may: delete one first",
                             {"max_fleets": self.max_sessions}, retry_after=60)
        pipe = self.r.pipeline()
        pipe.delete("planner:f")
        if live:
            pipe.sadd("planner:f", *live)
        pipe.sadd("planner:f", fid)
        pipe.hset(self._key(fid), mapping={"rev": 1, "state": state})
        pipe.pexpire(self._key(fid), int(self.idle_s * 1000))
        self._call(pipe.execute)

    def get(self, fid: str) -> tuple[int, bytes]:
        rev, state = self._call(self.r.hmget, self._key(fid), "rev", "state")
        if rev is None or state is None:
            raise unknown_fleet(fid)
        return int(rev), state

    def rev(self, fid: str) -> int:
        """The session's revision (cheaper than :meth:`get`: nothing decoded)."""
        rev = self._call(self.r.hget, self._key(fid), "rev")
        if rev is None:
            raise unknown_fleet(fid)
        return int(rev)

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
                raise StepConflict("another change of this session is in flight",
                                   {"fleet_id": fid, "reason": "in_flight"})
            time.sleep(0.005)
        try:
            yield
        finally:
            self._call(self._release, keys=[key], args=[token])

    def write(self, fid: str, state: bytes, rev: int) -> int:
        done = self._call(self._write, keys=[self._key(fid)],
                          args=[rev, state, int(self.idle_s * 1000)])
        if done == -1:
            raise unknown_fleet(fid)
        if done == 0:
            raise LeaseLost()
        return rev + 1


def session_store(backend, max_sessions: int, idle_s: float):
    """The sessions beside a map store's backend: in its Redis, or in this process."""
    r = getattr(backend, "r", None)
    if isinstance(r, redis.Redis):
        return RedisSessions(r, max_sessions, idle_s)
    return LocalSessions(max_sessions, idle_s)
