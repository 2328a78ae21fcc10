"""Maps by reference: bundled maps (read-only), anonymous contents (content-derived ids,
``m…``), and named maps with numbered, immutable versions (``name`` is the latest,
``name@3`` one version), on a backend (:mod:`.files` or :mod:`.redis_store`).

A version is a content (the grid planned on) made from a base content (what was uploaded
or patched) with the name's keep-out zones applied on top. New versions come from an
upload (``PUT``), an edit (``PATCH``: operations on the latest) or a zone change, and are
committed with compare-and-set: when another replica committed first, an edit is applied
again on the new latest (or, with ``if_version``, refused with MAP_VERSION_CONFLICT).
Old versions are pruned past ``keep`` versions or ``max_age_s`` seconds, never the
latest nor one pinned by running work; contents no version uses are then dropped.

Parsed grids are cached by content id (contents never change, so the cache is never
stale), bounded in bytes. A change notice (pub/sub with Redis) tells other replicas the new
latest version; one that has the previous version in memory applies the same operations
to it (patching its search arrays) instead of decoding the new content. When the backend is
unreachable, maps in memory are still served (a name at the last version seen) and writes
answer STORE_UNAVAILABLE.
"""
from __future__ import annotations

import difflib
import io
import logging
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from planner_core import Grid
from planner_core.edits import apply_operations, parse_operations
from planner_core.formats.image import decode_image, encode_png

from ..errors import QuotaExceeded, ReadOnlyMap, StoreUnavailable, UnknownMap
from .bundled import load_bundled, scan_bundled
from .files import CONTENT_ID, NAME, VERSION, FileBackend
from .grids import GridCache
from .records import content_id, describe, now_stamp, with_zones
from .versions import WRITE_S_PER_CELL, NamedMaps

log = logging.getLogger("planner")
#: a page of GET /v1/maps
PAGE, MAX_PAGE = 100, 1000


class MapStore(NamedMaps):
    def __init__(self, data_dir: Path, bundled_dirs: list[Path], cache_bytes: int,
                 max_cells: int, max_maps: int, max_bytes: int, backend=None,
                 keep_versions: int = 20, max_age_s: float = 7 * 86400.0,
                 thread_init=None, edit_timeout_s: float = 60.0):
        self.backend = backend or FileBackend(data_dir)
        self.max_cells = max_cells
        self.max_maps, self.max_bytes = max_maps, max_bytes
        self.keep_versions, self.max_age_s = keep_versions, max_age_s
        #: the time one PATCH may spend applying its operations (all attempts)
        self.edit_timeout_s = edit_timeout_s
        self.grids = GridCache(cache_bytes, thread_init)
        self._lock = threading.Lock()
        #: the latest version of each name seen here: (version, content id)
        self._latest: dict[str, tuple[int, str]] = {}
        self._name_locks: dict[str, threading.Lock] = {}
        #: seconds per cell of this replica's last version writes (an edit's reserve)
        self._write_costs: deque[float] = deque([WRITE_S_PER_CELL], maxlen=8)
        self.bundled = scan_bundled(bundled_dirs)
        self.backend.listen(self._on_notice)

    # ---- references --------------------------------------------------------------------
    def kind(self, ref: str) -> str:
        """``bundled``, ``content`` or ``name`` (UNKNOWN_MAP for a malformed ref)."""
        if not isinstance(ref, str):
            raise self._unknown(ref)
        if ref in self.bundled:
            return "bundled"
        if CONTENT_ID.match(ref):
            return "content"
        name, at, v = ref.partition("@")
        # a version is 1-9 ASCII digits (str.isdigit() also takes '²', which int() refuses)
        if NAME.match(name) and (not at or VERSION.fullmatch(v)):
            return "name"
        raise self._unknown(ref)

    def _version_of(self, ref: str) -> tuple[str, dict]:
        """A name's (or ``name@v``'s) version record, UNKNOWN_MAP when there is none."""
        name, _, v = ref.partition("@")
        if v:
            rec = self.backend.version(name, int(v))
        else:
            record = self.backend.record(name)
            rec = None if record is None else self.backend.version(name, record["latest"])
        if rec is None:
            raise self._unknown(ref)
        return name, rec

    def resolve(self, ref: str) -> tuple[Grid, str]:
        """The grid of a reference and the label of what was used (``name@3`` for a
        name, else the ref)."""
        kind = self.kind(ref)
        if kind != "name":
            return self.grid(ref), ref
        try:
            name, rec = self._version_of(ref)
        except StoreUnavailable:
            seen = self._latest.get(ref.partition("@")[0])
            cached = self.cached(seen[1]) if seen and "@" not in ref else None
            if cached is None:
                raise
            return cached, f"{ref}@{seen[0]}"
        if "@" not in ref:
            self._seen(name, rec["version"], rec["map_id"])
        return self.grid(rec["map_id"]), f"{name}@{rec['version']}"

    def _seen(self, name: str, version: int, mid: str) -> None:
        with self._lock:
            if version >= self._latest.get(name, (0, ""))[0]:
                self._latest[name] = (version, mid)

    def _unknown(self, ref: Any) -> UnknownMap:
        """UNKNOWN_MAP naming the maps whose names are near ``ref`` (a typo), if any."""
        ref = str(ref)[:100]
        try:
            known = list(self.bundled) + self.backend.names()
        except StoreUnavailable:               # the shared store is away: no suggestions
            known = list(self.bundled)
        near = difflib.get_close_matches(ref.split("@")[0], known, n=5, cutoff=0.6)
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        return UnknownMap(f"no map with this id, name or version{hint}; GET /v1/maps lists "
                          "the maps", {"map_id": ref, "near": near})

    # ---- contents ----------------------------------------------------------------------
    def _store_content(self, grid: Grid, meta_extra: dict,
                       prepare: bool = True) -> tuple[str, dict, bool]:
        """Store ``grid``; with ``prepare`` its search caches are built before this returns
        (else in the background)."""
        mid = content_id(grid)
        png = encode_png(grid)
        cost = None
        if grid.cost is not None:
            buf = io.BytesIO()
            np.save(buf, grid.cost.astype(np.float64), allow_pickle=False)
            cost = buf.getvalue()
        meta = {"map_id": mid, "bundled": False, "created_at": now_stamp(),
                "bytes": len(png) + (len(cost) if cost else 0), **describe(grid), **meta_extra}
        meta, created = self.backend.put_content(mid, meta, png, cost,
                                                 lambda size: self._check_quota(mid, size))
        self.grids.remember(mid, grid)
        if prepare:
            self.grids.prepare(mid, grid)
        else:
            self.grids.prepare_later(mid, grid)
        return mid, meta, created

    def _check_quota(self, mid: str, size: int) -> None:
        """QUOTA_EXCEEDED unless a content of ``size`` bytes fits; contents that pruning
        left unused are dropped first (those older than QUOTA_GRACE_S), so a map edited
        all day never fills the store."""
        count, used = self.backend.usage()
        if count + 1 > self.max_maps or used + size > self.max_bytes:
            self._collect(full=True)
            count, used = self.backend.usage()
        if count + 1 > self.max_maps or used + size > self.max_bytes:
            raise QuotaExceeded("the map store is full: delete maps first", {
                "maps": count, "max_maps": self.max_maps, "bytes": used,
                "new_bytes": size, "max_bytes": self.max_bytes})

    def put(self, grid: Grid, name: str | None = None) -> tuple[dict, bool]:
        """Store ``grid`` anonymously (its content id); with a ``name`` that is free or
        names a map already, it also becomes that map's next version. Returns the
        metadata and whether the content was new. The answer names only this request's
        ``name``: a content that another request stored under a name is not labelled
        with it."""
        label = (name or "")[:200] or None
        mid, meta, created = self._store_content(grid, {"anonymous": True, "name": label})
        meta = {**meta, "name": label}
        if name is not None and NAME.match(name) and name not in self.bundled:
            info = self.put_version(name, grid)
            meta = {**meta, "version": info["version"], "name": name}
        return meta, created

    def stored_bytes(self) -> int:
        return self.backend.usage()[1]

    # ---- notices -----------------------------------------------------------------------
    def _on_notice(self, n: dict) -> None:
        """Another replica's new version: remember it, and build it from the previous one
        when that is in memory (the same operations, patched search arrays)."""
        try:
            name, version, mid = n["name"], int(n["version"]), n["map_id"]
        except (KeyError, TypeError, ValueError):
            return
        self._seen(name, version, mid)
        parent = n.get("parent_map_id")
        if parent is None or self.cached(mid) is not None:
            return
        old = self.cached(parent)
        if old is None:
            return
        try:
            grid = apply_operations(old, parse_operations(n["operations"]),
                                    n.get("frame", "cell"),
                                    time.perf_counter() + self.edit_timeout_s)
            record = self.backend.record(name)
            zones = (record or {}).get("zones") or {}
            if zones:
                grid = with_zones(grid, zones)
        except Exception:                  # a notice never breaks the listener
            log.exception("could not apply a map change notice")
            return
        if content_id(grid) == mid:
            self.grids.remember(mid, grid)
            self.grids.prepare_later(mid, grid)

    # ---- reads -------------------------------------------------------------------------
    def meta(self, ref: str) -> dict:
        kind = self.kind(ref)
        if kind == "bundled":
            b = self.bundled[ref]
            extra = {k: v for k, v in b.items() if k not in ("file", "image", "id")}
            return {"map_id": ref, "bundled": True, **extra, **describe(self.grid(ref))}
        if kind == "content":
            meta = self.backend.content_meta(ref)
            if meta is None:
                raise self._unknown(ref)
            return meta
        name, rec = self._version_of(ref)
        return self.describe_version(name, rec)

    def list(self, cursor: str | None = None, limit: int = PAGE) -> tuple[list[dict], str | None]:
        """A page of maps: bundled first, then named maps (their latest version), then
        anonymous contents, after ``cursor`` (the last ref of the previous page)."""
        ids = list(self.bundled) + self.backend.names()
        anonymous = []
        for mid in self.backend.content_ids():
            meta = self.backend.content_meta(mid)
            if meta is not None and meta.get("anonymous"):
                anonymous.append(mid)
        ids += anonymous
        start = ids.index(cursor) + 1 if cursor in ids else 0
        page, out = ids[start:start + limit], []
        for ref in page:
            try:
                out.append(self.meta(ref))
            except UnknownMap:          # deleted meanwhile
                continue
        more = start + limit < len(ids)
        return out, (page[-1] if more and page else None)

    def delete(self, ref: str) -> None:
        kind = self.kind(ref)
        if kind == "bundled":
            raise ReadOnlyMap("bundled maps cannot be deleted", {"map_id": ref})
        if kind == "name":
            if "@" in ref:
                raise ReadOnlyMap("a version cannot be deleted; delete the name",
                                  {"map_id": ref})
            if not self.backend.delete_name(ref):
                raise self._unknown(ref)
            with self._lock:
                self._latest.pop(ref, None)
            self.backend.publish({"name": ref, "deleted": True})
            return
        meta = self.backend.content_meta(ref)
        if meta is None or not meta.get("anonymous"):
            raise self._unknown(ref)
        used = [f"{name}@{v['version']}" for name in self.backend.names()
                for v in self.backend.versions(name) if ref in (v["map_id"], v["base_id"])]
        if used:
            raise ReadOnlyMap("this map is a version of a named map: delete the name first",
                              {"map_id": ref, "used_by": used[:20]})
        self.backend.delete_content(ref)
        self.grids.forget(ref)

    def cached(self, ref: str) -> Grid | None:
        """The parsed map if it is in memory already, else None (no I/O)."""
        if not isinstance(ref, str):
            return None
        if self.kind_or_none(ref) == "name" and "@" not in ref:
            seen = self._latest.get(ref)
            ref = seen[1] if seen else ref
        return self.grids.peek(ref)

    def kind_or_none(self, ref: str) -> str | None:
        try:
            return self.kind(ref)
        except UnknownMap:
            return None

    def grid(self, ref: str) -> Grid:
        """The parsed grid of a bundled id or a content id (cached)."""
        if not isinstance(ref, str):
            raise self._unknown(ref)
        g = self.grids.get(ref)
        if g is None:
            g = self._load(ref)
            self.grids.prepare_later(ref, g)
        self.grids.remember(ref, g)
        return g

    def _load(self, ref: str) -> Grid:
        if ref in self.bundled:
            return load_bundled(self.bundled[ref], self.max_cells)
        got = self.backend.get_content(ref) if CONTENT_ID.match(ref) else None
        if got is None:
            raise self._unknown(ref)
        meta, data, cost_bytes = got
        cost = np.load(io.BytesIO(cost_bytes), allow_pickle=False) if cost_bytes else None
        o = meta.get("origin") or {"x": 0.0, "y": 0.0}
        g = decode_image(data, resolution=meta.get("resolution"), origin=(o["x"], o["y"]),
                         max_cells=max(self.max_cells, meta["width"] * meta["height"]))
        if cost is not None or o.get("yaw"):
            g = Grid(g.blocked, unknown=g.unknown, cost=cost, resolution=g.resolution,
                     origin=g.origin, yaw=o.get("yaw") or 0.0)
        return g

    def image(self, ref: str) -> bytes:
        kind = self.kind(ref)
        if kind == "name":
            ref = self._version_of(ref)[1]["map_id"]
        elif kind == "content":
            got = self.backend.get_content(ref)
            if got is None:
                raise self._unknown(ref)
            return got[1]
        return encode_png(self.grid(ref))

    def cache_stats(self) -> dict[str, int]:
        return self.grids.stats()

    def healthy(self) -> bool:
        return self.backend.healthy()

    def close(self) -> None:
        """Stop preparing maps (one in progress finishes) and close the backend."""
        self.grids.close()
        self.backend.close()
