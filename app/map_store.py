"""Stored maps: a data directory written atomically, plus read-only bundled maps.

A stored map is two or three files named by its content-derived id: ``<id>.png`` (the map,
map_saver encoding), ``<id>.cost.npy`` (its cost layer, if any) and ``<id>.json`` (its
metadata). Each is written to a temporary file, fsynced and renamed into place, and the
JSON is written last: it is what makes a map exist. Creating and deleting one id is
serialised by a lock per id, in this process (a mutex) and across processes sharing the
directory (``flock`` on ``.locks/<id>``), and a delete removes the JSON first. So a crash
or a race leaves either the whole map or none of it; a re-POST of a map whose files are
incomplete writes them again; and at start-up metadata without its files and files without
metadata are removed. Ids are checked against a strict pattern before any path is built.

The store has a quota (maps and bytes on disk; past it 507 QUOTA_EXCEEDED); a write that
fails for lack of space answers 507 STORAGE_FULL and leaves nothing behind. Parsed grids,
with the search arrays they accumulate, are kept in an LRU cache bounded in bytes.
"""
from __future__ import annotations

import errno
import fcntl
import hashlib
import io
import json
import os
import re
import tempfile
import threading
import time
from collections import OrderedDict
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from planner_core import Grid
from planner_core.formats import load_map_file
from planner_core.formats.image import decode_image, encode_png

from .errors import QuotaExceeded, ReadOnlyMap, StorageFull, UnknownMap

STORED_ID = re.compile(r"^m[0-9a-f]{24}$")
#: errno values that mean "no room": disk full, file size limit, disk quota
NO_SPACE = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT}
#: a page of GET /v1/maps
PAGE, MAX_PAGE = 100, 1000


def map_id(grid: Grid) -> str:
    """Content-derived id: the same map (cells, unknowns, resolution, origin) -> the same id."""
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


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` by temp file, fsync and rename; STORAGE_FULL (and no temp
    file left) when there is no room."""
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    except OSError as e:
        raise _storage_error(e) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise _storage_error(e) from None
        raise
    dfd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)


def _storage_error(e: OSError) -> Exception:
    if e.errno in NO_SPACE:
        return StorageFull("no room to store the map", {"reason": os.strerror(e.errno)})
    return e


def describe(grid: Grid) -> dict[str, Any]:
    return {"width": grid.width, "height": grid.height, "resolution": grid.resolution,
            "origin": {"x": grid.origin[0], "y": grid.origin[1], "yaw": grid.yaw},
            "blocked_cells": int(grid.blocked.sum()),
            "unknown_cells": 0 if grid.unknown is None else int(grid.unknown.sum()),
            "cost_layer": grid.cost is not None}


class MapStore:
    """Maps by id: stored ones in ``data_dir/maps``, bundled ones read-only."""

    def __init__(self, data_dir: Path, bundled_dirs: list[Path], cache_bytes: int,
                 max_cells: int, max_maps: int, max_bytes: int):
        self.dir = Path(data_dir) / "maps"
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / ".locks").mkdir(exist_ok=True)
        self.max_cells, self.cache_bytes = max_cells, cache_bytes
        self.max_maps, self.max_bytes = max_maps, max_bytes
        self._cache: OrderedDict[str, Grid] = OrderedDict()
        self._lock = threading.Lock()
        self._id_locks: dict[str, threading.Lock] = {}
        self._metas: dict[str, dict] = {}
        #: map lookups served from the cache, and those that decoded a map
        self.hits = self.misses = 0
        self._repair()
        self.bundled = self._scan_bundled(bundled_dirs)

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

    # ---- files of a stored map ---------------------------------------------------------
    def _files(self, mid: str) -> tuple[Path, Path, Path]:
        """``(png, cost, meta)`` paths of a stored id (UNKNOWN_MAP for anything else)."""
        if not isinstance(mid, str) or not STORED_ID.match(mid):
            raise self._unknown(mid)
        return (self.dir / f"{mid}.png", self.dir / f"{mid}.cost.npy",
                self.dir / f"{mid}.json")

    def _complete(self, mid: str, meta: dict) -> bool:
        png, cost, _ = self._files(mid)
        return png.is_file() and (cost.is_file() or not meta.get("cost_layer"))

    @contextmanager
    def _locked(self, mid: str):
        """The id's lock, in this process and across processes sharing the directory."""
        with self._lock:
            lock = self._id_locks.setdefault(mid, threading.Lock())
        with lock:
            fd = os.open(self.dir / ".locks" / mid, os.O_CREAT | os.O_RDWR, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                yield
            finally:
                os.close(fd)

    def _read_meta(self, mid: str) -> dict | None:
        try:
            return json.loads(self._files(mid)[2].read_text())
        except (OSError, ValueError):
            return None

    def _repair(self) -> None:
        """Start-up check: remove temporary files, metadata whose files are missing, and
        files whose metadata never landed (a crash or a race mid-write)."""
        for p in self.dir.glob(".tmp-*"):
            p.unlink(missing_ok=True)
        for p in self.dir.glob("m*.json"):
            mid = p.stem
            meta = self._read_meta(mid) if STORED_ID.match(mid) else None
            if meta is None or not self._complete(mid, meta):
                p.unlink(missing_ok=True)
            else:
                self._metas[mid] = meta
        for p in list(self.dir.glob("m*.png")) + list(self.dir.glob("m*.cost.npy")):
            mid = p.name.split(".")[0]
            if STORED_ID.match(mid) and mid not in self._metas:
                p.unlink(missing_ok=True)

    @staticmethod
    def _unknown(mid: Any) -> UnknownMap:
        return UnknownMap("no map with this id (stored maps are per replica: POST it to "
                          "/v1/maps again)", {"map_id": str(mid)[:100]})

    # ---- writes ------------------------------------------------------------------------
    def stored_bytes(self) -> int:
        return sum(m.get("bytes", 0) for m in list(self._metas.values()))

    def put(self, grid: Grid, name: str | None = None) -> tuple[dict, bool]:
        """Store ``grid``; returns its metadata and whether it was new (a map whose files
        were incomplete is written again and counts as new)."""
        mid = map_id(grid)
        png_path, cost_path, meta_path = self._files(mid)
        with self._locked(mid):
            meta = self._read_meta(mid)
            if meta is not None and self._complete(mid, meta):
                self._metas[mid] = meta
                return meta, False
            png = encode_png(grid)
            cost = None
            if grid.cost is not None:
                buf = io.BytesIO()
                np.save(buf, grid.cost.astype(np.float64), allow_pickle=False)
                cost = buf.getvalue()
            size = len(png) + (len(cost) if cost else 0)
            self._check_quota(mid, size)
            meta = {"map_id": mid, "name": (name or mid)[:200], "bundled": False,
                    "created_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "bytes": size, **describe(grid)}
            try:
                _atomic_write(png_path, png)
                if cost is not None:
                    _atomic_write(cost_path, cost)
                _atomic_write(meta_path, json.dumps(meta).encode())
            except BaseException:
                for p in (meta_path, cost_path, png_path):
                    p.unlink(missing_ok=True)
                raise
            self._metas[mid] = meta
        self._remember(mid, grid)
        return meta, True

    def _check_quota(self, mid: str, size: int) -> None:
        others = {k: v for k, v in self._metas.items() if k != mid}
        used = sum(m.get("bytes", 0) for m in others.values())
        if len(others) + 1 > self.max_maps or used + size > self.max_bytes:
            raise QuotaExceeded("the map store is full: delete maps first", {
                "maps": len(others), "max_maps": self.max_maps, "bytes": used,
                "new_bytes": size, "max_bytes": self.max_bytes})

    def delete(self, mid: str) -> None:
        if mid in self.bundled:
            raise ReadOnlyMap("bundled maps cannot be deleted", {"map_id": mid})
        png, cost, meta_path = self._files(mid)
        with self._locked(mid):
            if not meta_path.exists():
                raise self._unknown(mid)
            meta_path.unlink(missing_ok=True)   # the map stops existing here
            png.unlink(missing_ok=True)
            cost.unlink(missing_ok=True)
            self._metas.pop(mid, None)
        with self._lock:
            self._cache.pop(mid, None)

    # ---- reads -------------------------------------------------------------------------
    def meta(self, mid: str) -> dict:
        if mid in self.bundled:
            b = self.bundled[mid]
            extra = {k: v for k, v in b.items() if k not in ("file", "image", "id")}
            return {"map_id": mid, "bundled": True, **extra, **describe(self.grid(mid))}
        self._files(mid)
        meta = self._read_meta(mid)
        if meta is None or not self._complete(mid, meta):
            raise self._unknown(mid)
        return meta

    def list(self, cursor: str | None = None, limit: int = PAGE) -> tuple[list[dict], str | None]:
        """A page of maps, bundled first, then stored ones by id, after ``cursor`` (the
        last id of the previous page); and the cursor of the next page, or None."""
        ids = list(self.bundled) + sorted(
            p.stem for p in self.dir.glob("m*.json") if STORED_ID.match(p.stem))
        start = ids.index(cursor) + 1 if cursor in ids else 0
        page, out = ids[start:start + limit], []
        for mid in page:
            try:
                out.append(self.meta(mid))
            except UnknownMap:          # deleted meanwhile
                continue
        more = start + limit < len(ids)
        return out, (page[-1] if more and page else None)

    def cached(self, mid: str) -> Grid | None:
        """The parsed map if it is in memory already, else None (no I/O)."""
        with self._lock:
            return self._cache.get(mid) if isinstance(mid, str) else None

    def grid(self, mid: str) -> Grid:
        """The parsed map (cached)."""
        if not isinstance(mid, str):
            raise self._unknown(mid)
        with self._lock:
            g = self._cache.get(mid)
            if g is not None:
                self._cache.move_to_end(mid)
                self.hits += 1
        if g is None:
            g = self._load(mid)
            self.misses += 1
        self._remember(mid, g)
        return g

    def _load(self, mid: str) -> Grid:
        if mid in self.bundled:
            return self._load_bundled(self.bundled[mid])
        png, cost_path, _ = self._files(mid)
        meta = self.meta(mid)
        try:
            data = png.read_bytes()
            cost = np.load(cost_path, allow_pickle=False) if meta.get("cost_layer") else None
        except FileNotFoundError:
            raise self._unknown(mid) from None
        o = meta.get("origin") or {"x": 0.0, "y": 0.0}
        g = decode_image(data, resolution=meta.get("resolution"), origin=(o["x"], o["y"]),
                         max_cells=max(self.max_cells, meta["width"] * meta["height"]))
        if cost is not None or o.get("yaw"):
            g = Grid(g.blocked, unknown=g.unknown, cost=cost, resolution=g.resolution,
                     origin=g.origin, yaw=o.get("yaw") or 0.0)
        return g

    def image(self, mid: str) -> bytes:
        if mid in self.bundled:
            return encode_png(self.grid(mid))
        png, _, _ = self._files(mid)
        self.meta(mid)
        try:
            return png.read_bytes()
        except FileNotFoundError:
            raise self._unknown(mid) from None

    def _remember(self, mid: str, grid: Grid) -> None:
        """Keep ``grid`` as the newest entry and trim the cache to its byte budget,
        counting each grid's search arrays: the oldest maps go first, and a map alone over
        the budget keeps only its newest search arrays."""
        with self._lock:
            self._cache[mid] = grid
            self._cache.move_to_end(mid)
            sizes = {k: g.nbytes for k, g in self._cache.items()}
            total = sum(sizes.values())
            while total > self.cache_bytes and len(self._cache) > 1:
                old, _ = self._cache.popitem(last=False)
                total -= sizes[old]
        if total > self.cache_bytes:
            grid.trim_search_grids(1)

    def cache_stats(self) -> dict[str, int]:
        with self._lock:
            grids = list(self._cache.values())
        return {"maps": len(grids), "bytes": sum(g.nbytes for g in grids)}
