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

import calendar
import hashlib
import io
import json
import logging
import random
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from planner_core import Grid
from planner_core.edits import Operation, apply_operations, parse_operations
from planner_core.errors import InvalidRequest
from planner_core.formats import load_map_file
from planner_core.formats.image import decode_image, encode_png

from ..errors import (MapVersionConflict, QuotaExceeded, ReadOnlyMap, StoreUnavailable,
                      UnknownMap)
from .files import CONTENT_ID, NAME, VERSION, FileBackend

log = logging.getLogger("planner")
#: a page of GET /v1/maps
PAGE, MAX_PAGE = 100, 1000
#: compare-and-set attempts of one edit before MAP_VERSION_CONFLICT (another replica's
#: edit landed each time), with a random pause of up to 2^k ms between them
CAS_ATTEMPTS = 12
#: a content no version uses is dropped only once it is this old (a version being
#: committed right now may be about to use it)
GRACE_S = 600.0


def content_id(grid: Grid) -> str:
    """Content-derived id: the same map (cells, unknowns, costs, frame) -> the same id."""
    h = hashlib.sha256(b"gridmap-v1")
    h.update(np.asarray(grid.shape, np.int64).tobytes())
    h.update(np.packbits(grid.blocked).tobytes())
    if grid.unknown is not None:
        h.update(b"u" + np.packbits(grid.unknown).tobytes())
    if grid.cost is not None:
        h.update(b"c" + grid.cost.astype(np.float64).tobytes())
    h.update(repr((grid.resolution, grid.origin)).encode())
    if grid.yaw:
        h.update(repr(grid.yaw).encode())
    return "m" + h.hexdigest()[:24]


def describe(grid: Grid) -> dict[str, Any]:
    return {"width": grid.width, "height": grid.height, "resolution": grid.resolution,
            "origin": {"x": grid.origin[0], "y": grid.origin[1], "yaw": grid.yaw},
            "blocked_cells": int(grid.blocked.sum()),
            "unknown_cells": 0 if grid.unknown is None else int(grid.unknown.sum()),
            "cost_layer": grid.cost is not None}


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _epoch(stamp: str) -> float:
    return float(calendar.timegm(time.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ")))


def _zone_ops(zones: dict[str, dict]) -> tuple[list[Operation], list[str]]:
    """The zones' operations in name order, each in its own frame."""
    ops = []
    for name in sorted(zones):
        z = zones[name]
        ops.append((parse_operations([{k: v for k, v in z.items() if k != "frame"}])[0],
                    z.get("frame", "cell")))
    return ops, sorted(zones)


def _with_zones(grid: Grid, zones: dict[str, dict]) -> Grid:
    for op, frame in _zone_ops(zones)[0]:
        grid = apply_operations(grid, [op], frame)
    return grid


class MapStore:
    def __init__(self, data_dir: Path, bundled_dirs: list[Path], cache_bytes: int,
                 max_cells: int, max_maps: int, max_bytes: int, backend=None,
                 keep_versions: int = 20, max_age_s: float = 7 * 86400.0,
                 thread_init=None):
        self.backend = backend or FileBackend(data_dir)
        #: run first on the thread that prepares maps (binds the app's workspace pool)
        self.thread_init = thread_init
        self.max_cells, self.cache_bytes = max_cells, cache_bytes
        self.max_maps, self.max_bytes = max_maps, max_bytes
        self.keep_versions, self.max_age_s = keep_versions, max_age_s
        self._cache: OrderedDict[str, Grid] = OrderedDict()
        self._lock = threading.Lock()
        #: the latest version of each name seen here: (version, content id)
        self._latest: dict[str, tuple[int, str]] = {}
        self._name_locks: dict[str, threading.Lock] = {}
        #: map lookups served from the cache, and those that decoded a map
        self.hits = self.misses = 0
        self.bundled = self._scan_bundled(bundled_dirs)
        #: the thread that prepares stored maps, made when first needed, ended by close()
        self._preparer: ThreadPoolExecutor | None = None
        self._preparer_lock = threading.Lock()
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

    @staticmethod
    def _unknown(ref: Any) -> UnknownMap:
        return UnknownMap("no map with this id, name or version", {"map_id": str(ref)[:100]})

    # ---- bundled maps ------------------------------------------------------------------
    @staticmethod
    def _scan_bundled(dirs: list[Path]) -> dict[str, dict]:
        """Bundled maps: ``*.json`` metadata beside a PNG (the project's maps/), and
        MovingAI ``*.map`` files (listed as ``movingai-<name>``)."""
        out: dict[str, dict] = {}
        for d in dirs:
            d = Path(d)
            if not d.is_dir():
                continue
            for meta_path in sorted(d.glob("*.json")):
                try:
                    meta = json.loads(meta_path.read_text())
                    image = d / meta["image"]
                except (OSError, ValueError, KeyError, TypeError):
                    continue
                if image.is_file():
                    out[meta["id"]] = {**meta, "file": image}
            for mpath in sorted(d.glob("*.map")):
                out[f"movingai-{mpath.stem}"] = {
                    "id": f"movingai-{mpath.stem}", "name": mpath.stem, "file": mpath,
                    "description": f"MovingAI benchmark map {mpath.stem}"}
        return out

    def _load_bundled(self, meta: dict) -> Grid:
        path = meta["file"]
        if path.suffix == ".map":
            return load_map_file(path, self.max_cells)
        origin = meta.get("origin") or {"x": 0.0, "y": 0.0}
        return decode_image(path.read_bytes(), resolution=meta.get("resolution"),
                            origin=(origin["x"], origin["y"]), max_cells=self.max_cells)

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
        meta = {"map_id": mid, "bundled": False, "created_at": _now(),
                "bytes": len(png) + (len(cost) if cost else 0), **describe(grid), **meta_extra}
        meta, created = self.backend.put_content(mid, meta, png, cost,
                                                 lambda size: self._check_quota(mid, size))
        self._remember(mid, grid)
        if prepare:
            grid.prepare()
            self._trim(mid, grid)          # counted with what preparing built
        else:
            self._prepare_later(mid, grid)
        return mid, meta, created

    def _prepare_later(self, mid: str, grid: Grid) -> None:
        """Build ``grid``'s search caches off the request path (one thread: the kernels
        release the GIL, so requests go on meanwhile), then hold the cache to its budget
        with them counted."""
        def job():
            grid.prepare()
            self._trim(mid, grid)
        with self._preparer_lock:
            if self._preparer is None:
                self._preparer = ThreadPoolExecutor(1, thread_name_prefix="map-prepare",
                                                    initializer=self.thread_init)
            self._preparer.submit(job)

    def _check_quota(self, mid: str, size: int) -> None:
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

    def stored_maps(self) -> int:
        return self.backend.usage()[0]

    # ---- versions ----------------------------------------------------------------------
    def _check_name(self, name: str) -> None:
        if name in self.bundled:
            raise ReadOnlyMap("bundled maps cannot be changed", {"map_id": name})
        if not NAME.match(name) or CONTENT_ID.match(name):
            raise UnknownMap("a map name is 1-100 of A-Z a-z 0-9 . _ - (starting with a "
                             "letter or digit) and not a content id", {"name": name[:100]})

    def _commit(self, name: str, make, if_version: int | None, kind: str) -> dict:
        """Commit the version ``make(latest record or None, zones)`` builds as
        ``(base grid, zones)``, with compare-and-set retries."""
        self._check_name(name)
        with self._lock:
            local = self._name_locks.setdefault(name, threading.Lock())
        with local:                       # this replica's edits of a name, one at a time
            return self._commit_cas(name, make, if_version, kind)

    def _commit_cas(self, name: str, make, if_version: int | None, kind: str) -> dict:
        for attempt in range(CAS_ATTEMPTS):
            if attempt:
                time.sleep(random.uniform(0, 2 ** min(attempt, 9)) / 1000.0)
            record = self.backend.record(name)
            latest = 0 if record is None else record["latest"]
            if if_version is not None and if_version != latest:
                raise MapVersionConflict(
                    f"the map is at version {latest}, not {if_version}",
                    {"name": name, "version": latest, "if_version": if_version})
            zones = {} if record is None else dict(record.get("zones") or {})
            prev = None if record is None else self.backend.version(name, latest)
            base, effective, zones, parent = make(prev, zones)
            # a new upload is ready to plan on when PUT answers; an edit's caches follow
            now = kind == "put"
            base_id = self._store_content(base, {"anonymous": False},
                                          now and effective is base)[0]
            mid = (base_id if effective is base
                   else self._store_content(effective, {"anonymous": False}, now)[0])
            version = {"version": latest + 1, "map_id": mid, "base_id": base_id,
                       "zones": sorted(zones), "kind": kind, "created_at": _now(),
                       "parent": None if prev is None else prev["version"]}
            if self.backend.commit(name, latest, version, zones):
                self._seen(name, latest + 1, mid)
                self.backend.publish({"name": name, "version": latest + 1, "map_id": mid,
                                      **(parent or {})})
                self._prune(name, latest + 1)
                return self.describe_version(name, version, effective)
            if if_version is not None:
                raise MapVersionConflict("another edit landed first", {
                    "name": name, "if_version": if_version})
        raise MapVersionConflict(f"{CAS_ATTEMPTS} edits landed while this one was being "
                                 "made; retry", {"name": name})

    def put_version(self, name: str, grid: Grid, if_version: int | None = None) -> dict:
        """PUT: ``grid`` becomes the name's next version (the zones kept on top)."""
        def make(prev, zones):
            eff = _with_zones(grid, zones) if zones else grid
            return grid, eff, zones, None
        return self._commit(name, make, if_version, "put")

    def patch(self, name: str, operations: list[dict], frame: str = "cell",
              if_version: int | None = None) -> dict:
        """PATCH: the operations on the latest version make the next one."""
        ops = parse_operations(operations)
        if frame not in ("cell", "map"):
            raise InvalidRequest("frame must be cell or map", {"frame": frame})

        def make(prev, zones):
            if prev is None:
                raise self._unknown(name)
            effective = self.grid(prev["map_id"])
            base = effective if prev["base_id"] == prev["map_id"] else self.grid(prev["base_id"])
            new_base = apply_operations(base, ops, frame)
            new_eff = new_base
            if zones:   # the zones win: operations, then the zones again (see module)
                new_eff = _with_zones(apply_operations(effective, ops, frame), zones)
            return new_base, new_eff, zones, {"parent_map_id": prev["map_id"],
                                              "operations": operations, "frame": frame}
        return self._commit(name, make, if_version, "patch")

    def put_zone(self, name: str, zone: str, spec: dict, frame: str = "cell") -> dict:
        parse_operations([spec])
        if spec.get("op") == "clear":
            raise InvalidRequest("a zone blocks, marks unknown or sets a cost", {"op": "clear"})

        def make(prev, zones):
            if prev is None:
                raise self._unknown(name)
            zones = {**zones, zone: {**spec, "frame": frame}}
            base = self.grid(prev["base_id"])
            return base, _with_zones(base, zones), zones, None
        return self._commit(name, make, None, "zone")

    def delete_zone(self, name: str, zone: str) -> dict:
        def make(prev, zones):
            if prev is None or zone not in zones:
                raise UnknownMap("no such zone", {"name": name, "zone": zone})
            zones = {k: v for k, v in zones.items() if k != zone}
            base = self.grid(prev["base_id"])
            eff = _with_zones(base, zones) if zones else base
            return base, eff, zones, None
        return self._commit(name, make, None, "zone-removed")

    def zones(self, name: str) -> dict[str, dict]:
        record = self.backend.record(name)
        if record is None:
            raise self._unknown(name)
        return record.get("zones") or {}

    def versions(self, name: str) -> list[dict]:
        if self.backend.record(name) is None:
            raise self._unknown(name)
        return [self._version_info(name, v) for v in self.backend.versions(name)]

    def _version_info(self, name: str, v: dict) -> dict:
        return {"version": v["version"], "map_id": f"{name}@{v['version']}",
                "content_id": v["map_id"], "kind": v["kind"], "zones": v["zones"],
                "created_at": v["created_at"]}

    def describe_version(self, name: str, v: dict, grid: Grid | None = None) -> dict:
        meta = self.backend.content_meta(v["map_id"])
        if meta is None and grid is None:
            raise self._unknown(f"{name}@{v['version']}")
        meta = {**(meta or {}), **(describe(grid) if grid is not None else {})}
        record = self.backend.record(name) or {}
        return {**{k: meta[k] for k in ("width", "height", "resolution", "origin",
                                        "blocked_cells", "unknown_cells", "cost_layer")
                   if k in meta},
                "map_id": name if v["version"] == record.get("latest") else
                f"{name}@{v['version']}", "name": name, "bundled": False,
                "version": v["version"], "latest_version": record.get("latest"),
                "content_id": v["map_id"], "zones": v["zones"], "kind": v["kind"],
                "created_at": v["created_at"]}

    # ---- pruning -----------------------------------------------------------------------
    @contextmanager
    def pinned(self, ref: str, ttl_s: float):
        """Keep the version ``ref`` resolves to from being pruned while the block runs."""
        if not isinstance(ref, str) or self.kind(ref) != "name":
            yield ref
            return
        name, rec = self._version_of(ref)
        self.backend.pin(name, rec["version"], ttl_s)
        try:
            yield f"{name}@{rec['version']}"
        finally:
            try:
                self.backend.unpin(name, rec["version"])
            except StoreUnavailable:
                pass                       # the pin expires by itself

    def _prune(self, name: str, latest: int) -> None:
        try:
            versions = self.backend.versions(name)
            pinned = self.backend.pinned(name)
            cutoff = time.time() - self.max_age_s
            old = [v for v in versions if v["version"] < latest and v["version"] not in pinned
                   and (v["version"] <= latest - self.keep_versions
                        or _epoch(v["created_at"]) < cutoff)]
            if old:
                self.backend.drop_versions(name, [v["version"] for v in old])
                self._collect()
        except StoreUnavailable:
            pass

    def _collect(self) -> None:
        """Drop contents that no version uses, were not stored anonymously, and are older
        than the grace period."""
        used = set()
        for name in self.backend.names():
            for v in self.backend.versions(name):
                used.update((v["map_id"], v["base_id"]))
        cutoff = time.time() - GRACE_S
        for mid in self.backend.content_ids():
            if mid in used:
                continue
            meta = self.backend.content_meta(mid)
            if meta is None or meta.get("anonymous"):
                continue
            if _epoch(meta["created_at"]) < cutoff:
                self.backend.delete_content(mid)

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
            grid = apply_operations(old, parse_operations(n["operations"]), n.get("frame", "cell"))
            record = self.backend.record(name)
            zones = (record or {}).get("zones") or {}
            if zones:
                grid = _with_zones(grid, zones)
        except Exception:                  # a notice never breaks the listener
            log.exception("could not apply a map change notice")
            return
        if content_id(grid) == mid:
            self._remember(mid, grid)
            self._prepare_later(mid, grid)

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
        with self._lock:
            self._cache.pop(ref, None)

    def cached(self, ref: str) -> Grid | None:
        """The parsed map if it is in memory already, else None (no I/O)."""
        if not isinstance(ref, str):
            return None
        if self.kind_or_none(ref) == "name" and "@" not in ref:
            seen = self._latest.get(ref)
            ref = seen[1] if seen else ref
        with self._lock:
            return self._cache.get(ref)

    def kind_or_none(self, ref: str) -> str | None:
        try:
            return self.kind(ref)
        except UnknownMap:
            return None

    def grid(self, ref: str) -> Grid:
        """The parsed grid of a bundled id or a content id (cached)."""
        if not isinstance(ref, str):
            raise self._unknown(ref)
        with self._lock:
            g = self._cache.get(ref)
            if g is not None:
                self._cache.move_to_end(ref)
                self.hits += 1
        if g is None:
            g = self._load(ref)
            self.misses += 1
            self._prepare_later(ref, g)
        self._remember(ref, g)
        return g

    def _load(self, ref: str) -> Grid:
        if ref in self.bundled:
            return self._load_bundled(self.bundled[ref])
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

    def _remember(self, mid: str, grid: Grid) -> None:
        """Keep ``grid`` as the newest entry and hold the cache to its byte budget (again
        whenever the grid builds new search arrays)."""
        with self._lock:
            self._cache[mid] = grid
            self._cache.move_to_end(mid)
        grid.on_growth = lambda: self._trim(mid, grid)
        self._trim(mid, grid)

    def _trim(self, mid: str, grid: Grid) -> None:
        """Trim the cache to its byte budget, counting each grid's search arrays: the
        oldest maps go first, and a map alone over the budget keeps only its newest
        search arrays."""
        with self._lock:
            if self._cache.get(mid) is not grid:
                return
            sizes = {k: g.nbytes for k, g in self._cache.items()}
            total = sum(sizes.values())
            while total > self.cache_bytes and len(self._cache) > 1:
                old, _ = self._cache.popitem(last=False)
                total -= sizes[old]
        if total > self.cache_bytes:
            grid.trim_search_grids(1)

    def cache_stats(self) -> dict[str, int]:
        with self._lock:
            return {"maps": len(self._cache), "bytes": sum(g.nbytes for g in self._cache.values())}

    def healthy(self) -> bool:
        return self.backend.healthy()

    def close(self) -> None:
        """Stop preparing maps (one in progress finishes) and close the backend."""
        with self._preparer_lock:
            preparer, self._preparer = self._preparer, None
        if preparer is not None:
            preparer.shutdown(wait=False, cancel_futures=True)
        self.backend.close()
