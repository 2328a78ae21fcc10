"""Stored maps: a data directory written atomically, plus read-only bundled maps.

A stored map is two or three files named by its content-derived id, ``<id>.png`` (the
map, map_saver encoding), ``<id>.cost.npy`` (its cost layer, if any) and ``<id>.json`` (its
metadata), each written to a temporary file, fsynced and renamed into place; the JSON is
written last and is what makes a map exist, so a crash at any point leaves either the whole
map or none of it. Ids are checked against a
strict pattern before any path is built from them. Parsed grids are kept in a small LRU
cache, so planning on a stored map does not decode it again.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import re
import tempfile
import threading
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from planner_core import Grid
from planner_core.formats import load_map_file
from planner_core.formats.image import decode_image, encode_png

from .errors import ApiError

STORED_ID = re.compile(r"^m[0-9a-f]{24}$")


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
    return "m" + h.hexdigest()[:24]


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dfd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)


def describe(grid: Grid) -> dict[str, Any]:
    return {"width": grid.width, "height": grid.height, "resolution": grid.resolution,
            "origin": {"x": grid.origin[0], "y": grid.origin[1]},
            "blocked_cells": int(grid.blocked.sum()),
            "unknown_cells": 0 if grid.unknown is None else int(grid.unknown.sum()),
            "cost_layer": grid.cost is not None}


class MapStore:
    """Maps by id: stored ones in ``data_dir/maps``, bundled ones read-only."""

    def __init__(self, data_dir: Path, bundled_dirs: list[Path], cache_cells: int,
                 max_cells: int):
        self.dir = Path(data_dir) / "maps"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.max_cells = max_cells
        self.cache_cells = cache_cells
        self._cache: OrderedDict[str, Grid] = OrderedDict()
        self._lock = threading.Lock()
        self._cleanup()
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

    # ---- stored maps -------------------------------------------------------------------
    def _cleanup(self) -> None:
        """Remove temporary files and PNGs whose metadata never landed (a crash mid-write)."""
        for p in self.dir.glob(".tmp-*"):
            p.unlink(missing_ok=True)
        for p in list(self.dir.glob("m*.png")) + list(self.dir.glob("m*.cost.npy")):
            mid = p.name.split(".")[0]
            if STORED_ID.match(mid) and not (self.dir / f"{mid}.json").exists():
                p.unlink(missing_ok=True)

    def _paths(self, mid: str) -> tuple[Path, Path]:
        if not STORED_ID.match(mid):
            raise self._unknown(mid)
        return self.dir / f"{mid}.png", self.dir / f"{mid}.json"

    def _cost_path(self, mid: str) -> Path:
        return self.dir / f"{mid}.cost.npy"

    @staticmethod
    def _unknown(mid: str) -> ApiError:
        return ApiError("UNKNOWN_MAP", "no map with this id (stored maps are per replica: "
                        "POST it to /v1/maps again)", {"map_id": str(mid)[:100]})

    def put(self, grid: Grid, name: str | None = None) -> tuple[dict, bool]:
        """Store ``grid``; returns its metadata and whether it was new."""
        mid = map_id(grid)
        png, meta_path = self._paths(mid)
        if meta_path.exists():
            return self.meta(mid), False
        meta = {"map_id": mid, "name": (name or mid)[:200], "bundled": False,
                "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **describe(grid)}
        _atomic_write(png, encode_png(grid))
        if grid.cost is not None:
            buf = io.BytesIO()
            np.save(buf, grid.cost.astype(np.float64), allow_pickle=False)
            _atomic_write(self._cost_path(mid), buf.getvalue())
        _atomic_write(meta_path, json.dumps(meta).encode())
        self._remember(mid, grid)
        return meta, True

    def delete(self, mid: str) -> None:
        if mid in self.bundled:
            raise ApiError("READ_ONLY_MAP", "bundled maps cannot be deleted", {"map_id": mid})
        png, meta_path = self._paths(mid)
        if not meta_path.exists():
            raise self._unknown(mid)
        meta_path.unlink(missing_ok=True)   # the map stops existing here
        png.unlink(missing_ok=True)
        self._cost_path(mid).unlink(missing_ok=True)
        with self._lock:
            self._cache.pop(mid, None)

    def meta(self, mid: str) -> dict:
        if mid in self.bundled:
            b = self.bundled[mid]
            extra = {k: v for k, v in b.items() if k not in ("file", "image", "id")}
            return {"map_id": mid, "bundled": True, **extra, **describe(self.grid(mid))}
        _, meta_path = self._paths(mid)
        try:
            return json.loads(meta_path.read_text())
        except FileNotFoundError:
            raise self._unknown(mid) from None

    def list(self) -> list[dict]:
        out = [self.meta(mid) for mid in self.bundled]
        for p in sorted(self.dir.glob("m*.json")):
            if STORED_ID.match(p.stem):
                try:
                    out.append(json.loads(p.read_text()))
                except (OSError, ValueError):
                    continue
        return out

    def cached(self, mid: str) -> Grid | None:
        """The parsed map if it is in memory already, else None (no I/O)."""
        with self._lock:
            return self._cache.get(mid) if isinstance(mid, str) else None

    def grid(self, mid: str) -> Grid:
        """The parsed map (cached)."""
        if not isinstance(mid, str):
            raise self._unknown(str(mid))
        with self._lock:
            g = self._cache.get(mid)
            if g is not None:
                self._cache.move_to_end(mid)
                return g
        if mid in self.bundled:
            g = self._load_bundled(self.bundled[mid])
        else:
            png, meta_path = self._paths(mid)
            try:
                meta = json.loads(meta_path.read_text())
                data = png.read_bytes()
            except FileNotFoundError:
                raise self._unknown(mid) from None
            o = meta.get("origin") or {"x": 0.0, "y": 0.0}
            g = decode_image(data, resolution=meta.get("resolution"), origin=(o["x"], o["y"]),
                             max_cells=max(self.max_cells, meta["width"] * meta["height"]))
            if meta.get("cost_layer"):
                cost = np.load(self._cost_path(mid), allow_pickle=False)
                g = Grid(g.blocked, unknown=g.unknown, cost=cost, resolution=g.resolution,
                         origin=g.origin)
        self._remember(mid, g)
        return g

    def image(self, mid: str) -> bytes:
        if mid in self.bundled or not STORED_ID.match(mid):
            return encode_png(self.grid(mid))
        png, meta_path = self._paths(mid)
        if not meta_path.exists():
            raise self._unknown(mid)
        return png.read_bytes()

    def _remember(self, mid: str, grid: Grid) -> None:
        with self._lock:
            self._cache[mid] = grid
            self._cache.move_to_end(mid)
            total = sum(g.width * g.height for g in self._cache.values())
            while total > self.cache_cells and len(self._cache) > 1:
                _, old = self._cache.popitem(last=False)
                total -= old.width * old.height

