"""The map store in Redis (``PLANNER_STORE_URL=redis://...``): one store for every replica.

Keys (under ``planner:``): ``c:<id>`` a content (hash: meta, png, cost), ``c:sizes`` the
contents' sizes; ``n:<name>`` a named map's record (latest version, zones), ``n:<name>:v``
its versions, ``n:<name>:pins`` versions in use (sorted by expiry), ``n:index`` the names;
``id:<key>`` counters (VDA 5050 header ids).
A content is written in one HSET, before any version names it; a version is committed by a
Lua script that checks the latest version and writes the version and the record at once
(compare-and-set), so two replicas never lose an edit and a crash never leaves half a
version. Change notices go out on the ``planner:notices`` channel.

Durability is Redis's: with ``appendonly yes`` and ``appendfsync always`` an acknowledged
version survives a Redis crash (``everysec`` risks the last second). Connection errors
become STORE_UNAVAILABLE (503); the map store keeps serving the maps it has in memory.
"""
from __future__ import annotations

import json
import logging
import threading
import time
from typing import Any, Callable

import redis

from ..errors import StoreUnavailable
from .counters import COUNTER_TTL_S, MAX_COUNTERS, counters_full
from .files import CONTENT_ID, NAME

log = logging.getLogger("planner")
P = "planner:"
CHANNEL = P + "notices"

_NEXT_IDS = """
redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', ARGV[1] - ARGV[2])
local new = 0
for i = 2, #KEYS do
  if redis.call('EXISTS', KEYS[i]) == 0 then new = new + 1 end
end
if new > 0 and redis.call('ZCARD', KEYS[1]) + new > tonumber(ARGV[3]) then return false end
local out = {}
for i = 2, #KEYS do
  out[i - 1] = redis.call('INCRBY', KEYS[i], ARGV[4]) - ARGV[4]
  redis.call('PEXPIRE', KEYS[i], ARGV[2])
  redis.call('ZADD', KEYS[1], ARGV[1], KEYS[i])
end
redis.call('PEXPIRE', KEYS[1], ARGV[2])
return out
"""
_COMMIT = """
local rec = redis.call('HGET', KEYS[1], 'record')
local latest = 0
if rec then latest = cjson.decode(rec)['latest'] end
if latest ~= tonumber(ARGV[1]) then return 0 end
redis.call('HSET', KEYS[2], ARGV[2], ARGV[3])
redis.call('HSET', KEYS[1], 'record', ARGV[4])
redis.call('SADD', KEYS[3], ARGV[5])
return 1
"""


def _unavailable(e: Exception) -> StoreUnavailable:
    return StoreUnavailable("the shared map store (Redis) cannot be reached; maps in "
                            "memory are still served", {"reason": type(e).__name__})


class RedisBackend:
    def __init__(self, url: str):
        self.url = url
        self.r = redis.Redis.from_url(url, socket_timeout=2.0, socket_connect_timeout=1.0,
                                      health_check_interval=10)
        self._commit = self.r.register_script(_COMMIT)
        self._next_ids = self.r.register_script(_NEXT_IDS)
        self._listeners: list[Callable[[dict], None]] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _call(self, fn, *args):
        try:
            return fn(*args)
        except redis.RedisError as e:
            raise _unavailable(e) from None

    # ---- counters ----------------------------------------------------------------------
    def next_ids(self, scope: str, keys: list[str], count: int = 1) -> list[int]:
        """Per counter of ``keys`` (of ``scope``: VDA 5050 header ids, :mod:`.counters`),
        the first of its next ``count`` values: one script (INCRBY each), so replicas
        never hand out the same value. ``id:<scope>:<key>`` expires unused;
        ``ids:<scope>`` (a sorted set, by last use) counts the scope's counters."""
        firsts = self._call(self._next_ids, [P + f"ids:{scope}",
                                             *[P + f"id:{scope}:{k}" for k in keys]],
                            [int(time.time() * 1000), int(COUNTER_TTL_S * 1000),
                             MAX_COUNTERS, count])
        if firsts is None:
            raise counters_full()
        return [int(v) for v in firsts]

    # ---- contents ----------------------------------------------------------------------
    def content_meta(self, mid: str) -> dict | None:
        if not CONTENT_ID.match(mid):
            return None
        raw = self._call(self.r.hget, P + "c:" + mid, "meta")
        return None if raw is None else json.loads(raw)

    def get_content(self, mid: str) -> tuple[dict, bytes, bytes | None] | None:
        if not CONTENT_ID.match(mid):
            return None
        meta, png, cost = self._call(self.r.hmget, P + "c:" + mid, ["meta", "png", "cost"])
        if meta is None or png is None:
            return None
        return json.loads(meta), png, cost

    def put_content(self, mid: str, meta: dict, png: bytes, cost: bytes | None,
                    check: Callable[[int], None]) -> tuple[dict, bool]:
        old = self.content_meta(mid)
        if old is not None:
            if meta.get("anonymous") and not old.get("anonymous"):
                old = {**old, "anonymous": True, "name": meta.get("name")}
                self._call(self.r.hset, P + "c:" + mid, "meta", json.dumps(old))
            return old, False
        size = len(png) + (len(cost) if cost else 0)
        check(size)
        fields = {"meta": json.dumps(meta), "png": png}
        if cost is not None:
            fields["cost"] = cost

        def write():
            pipe = self.r.pipeline(transaction=True)
            pipe.hset(P + "c:" + mid, mapping=fields)
            pipe.hset(P + "c:sizes", mid, size)
            pipe.execute()
        self._call(write)
        return meta, True

    def delete_content(self, mid: str) -> bool:
        def delete():
            pipe = self.r.pipeline(transaction=True)
            pipe.delete(P + "c:" + mid)
            pipe.hdel(P + "c:sizes", mid)
            return pipe.execute()[0] > 0
        return self._call(delete)

    def content_ids(self) -> list[str]:
        return sorted(k.decode() for k in self._call(self.r.hkeys, P + "c:sizes"))

    def usage(self) -> tuple[int, int]:
        sizes = self._call(self.r.hvals, P + "c:sizes")
        return len(sizes), sum(int(s) for s in sizes)

    # ---- named maps --------------------------------------------------------------------
    def record(self, name: str) -> dict | None:
        if not NAME.match(name):
            return None
        raw = self._call(self.r.hget, P + "n:" + name, "record")
        return None if raw is None else json.loads(raw)

    def version(self, name: str, v: int) -> dict | None:
        raw = self._call(self.r.hget, P + f"n:{name}:v", str(v))
        return None if raw is None else json.loads(raw)

    def versions(self, name: str) -> list[dict]:
        raw = self._call(self.r.hvals, P + f"n:{name}:v")
        return sorted((json.loads(x) for x in raw), key=lambda v: v["version"])

    def commit(self, name: str, expected: int, version: dict, zones: dict) -> bool:
        rec = self.record(name)
        created = rec["created_at"] if rec else version["created_at"]
        record = {"name": name, "latest": expected + 1, "created_at": created, "zones": zones}
        done = self._call(self._commit, [P + "n:" + name, P + f"n:{name}:v", P + "n:index"],
                          [expected, expected + 1, json.dumps(version), json.dumps(record),
                           name])
        return bool(done)

    def drop_versions(self, name: str, versions: list[int]) -> None:
        if versions:
            self._call(self.r.hdel, P + f"n:{name}:v", *[str(v) for v in versions])

    def delete_name(self, name: str) -> bool:
        def delete():
            pipe = self.r.pipeline(transaction=True)
            pipe.delete(P + "n:" + name)
            pipe.delete(P + f"n:{name}:v", P + f"n:{name}:pins")
            pipe.srem(P + "n:index", name)
            return pipe.execute()[0] > 0
        return self._call(delete)

    def names(self) -> list[str]:
        return sorted(n.decode() for n in self._call(self.r.smembers, P + "n:index"))

    # ---- pins --------------------------------------------------------------------------
    def pin(self, name: str, v: int, ttl_s: float) -> None:
        self._call(self.r.zadd, P + f"n:{name}:pins", {str(v): time.time() + ttl_s})

    def unpin(self, name: str, v: int) -> None:
        self._call(self.r.zrem, P + f"n:{name}:pins", str(v))

    def pinned(self, name: str) -> set[int]:
        live = self._call(self.r.zrangebyscore, P + f"n:{name}:pins", time.time(), "+inf")
        return {int(v) for v in live}

    # ---- notices -----------------------------------------------------------------------
    def publish(self, notice: dict) -> None:
        try:
            self.r.publish(CHANNEL, json.dumps(notice))
        except redis.RedisError:            # the others read the record on their next plan
            log.warning("could not publish a map change notice")

    def listen(self, fn: Callable[[dict], None]) -> None:
        self._listeners.append(fn)
        if self._thread is None:
            self._thread = threading.Thread(target=self._listen, name="store-notices",
                                            daemon=True)
            self._thread.start()

    def _listen(self) -> None:
        while not self._stop.is_set():
            try:
                ps = self.r.pubsub(ignore_subscribe_messages=True)
                ps.subscribe(CHANNEL)
                while not self._stop.is_set():
                    msg = ps.get_message(timeout=1.0)
                    if msg and msg.get("type") == "message":
                        notice = json.loads(msg["data"])
                        for fn in list(self._listeners):
                            fn(notice)
            except (redis.RedisError, ValueError, OSError):
                time.sleep(0.5)             # Redis away: try again

    def healthy(self) -> bool:
        try:
            return bool(self.r.ping())
        except redis.RedisError:
            return False

    def close(self) -> None:
        self._stop.set()

    def describe(self) -> dict[str, Any]:
        return {"backend": "redis"}
