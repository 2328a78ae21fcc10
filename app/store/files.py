"""The map store on a local directory (the default: one machine).

Contents (immutable, by content-derived id) are two or three files: ``<id>.png`` (the map,
map_saver encoding), ``<id>.cost.npy`` (its cost layer, if any) and ``<id>.json`` (its
metadata), each written to a temporary file, fsynced and renamed into place, the JSON last:
it is what makes a content exist. Named maps live in ``names/<name>/``: one JSON per
version (``v<k>.json``), and ``record.json`` (the latest version, the zones), whose atomic
replacement is the commit of a new version. Writes of one id or one name are serialised by
a lock, in this process (a mutex) and across processes sharing the directory (``flock``).
So a crash leaves a whole version or none; at start-up, temporary files, metadata without
its files, files without metadata and versions past the record's latest are removed.
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable

from ..errors import StorageFull
from .counters import COUNTER_TTL_S, MAX_COUNTERS, counters_full

CONTENT_ID = re.compile(r"^m[0-9a-f]{24}$")
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
#: a version number in a reference (``name@3``): ASCII digits, at most 9
VERSION = re.compile(r"[0-9]{1,9}")
#: errno values that mean "no room": disk full, file size limit, disk quota
NO_SPACE = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT}


def atomic_write(path: Path, data: bytes) -> None:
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


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


class FileBackend:
    """Contents and named maps in ``data_dir/maps``."""

    url = "file"

    def __init__(self, data_dir: Path):
        self.dir = Path(data_dir) / "maps"
        (self.dir / ".locks").mkdir(parents=True, exist_ok=True)
        (self.dir / "names").mkdir(exist_ok=True)
        self._lock = threading.Lock()
        self._locks: dict[str, threading.Lock] = {}
        self._listeners: list[Callable[[dict], None]] = []
        self._metas: dict[str, dict] = {}
        self._repair()

    # ---- locking -----------------------------------------------------------------------
    @contextmanager
    def locked(self, key: str):
        """``key``'s lock, in this process and across processes sharing the directory."""
        with self._lock:
            lock = self._locks.setdefault(key, threading.Lock())
        with lock:
            fd = os.open(self.dir / ".locks" / key, os.O_CREAT | os.O_RDWR, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                yield
            finally:
                os.close(fd)

    # ---- counters ----------------------------------------------------------------------
    def next_ids(self, scope: str, keys: list[str], count: int = 1) -> list[int]:
        """Per counter of ``keys`` (of ``scope``: VDA 5050 header ids, both hex digests,
        :func:`app.store.counters.counter_names`), the first of its next ``count`` values
        (0, 1, 2, ... for count 1), which it hands out no more. One small file a counter,
        ``counters/<scope>/<key>``. A counter unused for :data:`COUNTER_TTL_S` starts
        over; a scope holds at most :data:`MAX_COUNTERS` (QUOTA_EXCEEDED past it)."""
        folder = self.dir / "counters" / scope
        out = []
        with self.locked("counters"):
            folder.mkdir(parents=True, exist_ok=True)
            new = sum(not (folder / key).exists() for key in keys)
            if new and self._live_counters(folder) + new > MAX_COUNTERS:
                raise counters_full()
            for key in keys:
                path = folder / key
                try:
                    expired = time.time() - path.stat().st_mtime > COUNTER_TTL_S
                    used = 0 if expired else int(path.read_bytes() or b"0")
                except FileNotFoundError:
                    used = 0
                atomic_write(path, str(used + count).encode())
                out.append(used)
        return out

    @staticmethod
    def _live_counters(folder: Path) -> int:
        """The counters of ``folder`` in use, the expired ones removed."""
        stale, live = time.time() - COUNTER_TTL_S, 0
        with os.scandir(folder) as entries:
            for e in entries:
                if e.stat().st_mtime < stale:
                    Path(e.path).unlink(missing_ok=True)
                else:
                    live += 1
        return live

    # ---- contents ----------------------------------------------------------------------
    def _files(self, mid: str) -> tuple[Path, Path, Path]:
        return (self.dir / f"{mid}.png", self.dir / f"{mid}.cost.npy",
                self.dir / f"{mid}.json")

    def _complete(self, mid: str, meta: dict) -> bool:
        png, cost, _ = self._files(mid)
        return png.is_file() and (cost.is_file() or not meta.get("cost_layer"))

    def content_meta(self, mid: str) -> dict | None:
        if not CONTENT_ID.match(mid):
            return None
        meta = _read_json(self._files(mid)[2])
        return meta if meta is not None and self._complete(mid, meta) else None

    def get_content(self, mid: str) -> tuple[dict, bytes, bytes | None] | None:
        meta = self.content_meta(mid)
        if meta is None:
            return None
        png, cost, _ = self._files(mid)
        try:
            return meta, png.read_bytes(), cost.read_bytes() if meta.get("cost_layer") else None
        except FileNotFoundError:
            return None

    def put_content(self, mid: str, meta: dict, png: bytes, cost: bytes | None,
                    check: Callable[[int], None]) -> tuple[dict, bool]:
        """Store a content unless it is there already (``check(size)`` may refuse it);
        returns its metadata and whether it was new. A content posted anonymously stays
        listed."""
        png_path, cost_path, meta_path = self._files(mid)
        with self.locked(mid):
            old = self.content_meta(mid)
            if old is not None:
                if meta.get("anonymous") and not old.get("anonymous"):
                    old = {**old, "anonymous": True, "name": meta.get("name")}
                    atomic_write(meta_path, json.dumps(old).encode())
                self._metas[mid] = old
                return old, False
            check(len(png) + (len(cost) if cost else 0))
            try:
                atomic_write(png_path, png)
                if cost is not None:
                    atomic_write(cost_path, cost)
                atomic_write(meta_path, json.dumps(meta).encode())
            except BaseException:
                for p in (meta_path, cost_path, png_path):
                    p.unlink(missing_ok=True)
                raise
            self._metas[mid] = meta
        return meta, True

    def delete_content(self, mid: str) -> bool:
        png, cost, meta_path = self._files(mid)
        with self.locked(mid):
            if not meta_path.exists():
                return False
            meta_path.unlink(missing_ok=True)   # the content stops existing here
            png.unlink(missing_ok=True)
            cost.unlink(missing_ok=True)
            self._metas.pop(mid, None)
        return True

    def content_ids(self) -> list[str]:
        return sorted(p.stem for p in self.dir.glob("m*.json") if CONTENT_ID.match(p.stem))

    def usage(self) -> tuple[int, int]:
        """(contents, bytes) stored."""
        metas = list(self._metas.values())
        return len(metas), sum(m.get("bytes", 0) for m in metas)

    # ---- named maps --------------------------------------------------------------------
    def _name_dir(self, name: str) -> Path:
        return self.dir / "names" / name

    def record(self, name: str) -> dict | None:
        return _read_json(self._name_dir(name) / "record.json") if NAME.match(name) else None

    def version(self, name: str, v: int) -> dict | None:
        rec = self.record(name)
        if rec is None or not 1 <= v <= rec["latest"]:
            return None
        return _read_json(self._name_dir(name) / f"v{v}.json")

    def versions(self, name: str) -> list[dict]:
        rec = self.record(name)
        if rec is None:
            return []
        out = [_read_json(self._name_dir(name) / f"v{k}.json") for k in range(1, rec["latest"] + 1)]
        return [v for v in out if v is not None]

    def commit(self, name: str, expected: int, version: dict, zones: dict) -> bool:
        """Make ``version`` (numbered ``expected + 1``) the latest, with ``zones``, if the
        latest is still ``expected`` (0: the name is new); False otherwise."""
        d = self._name_dir(name)
        with self.locked(f"name-{name}"):
            rec = self.record(name)
            latest = 0 if rec is None else rec["latest"]
            if latest != expected:
                return False
            d.mkdir(parents=True, exist_ok=True)
            atomic_write(d / f"v{expected + 1}.json", json.dumps(version).encode())
            created = rec["created_at"] if rec else version["created_at"]
            atomic_write(d / "record.json", json.dumps({
                "name": name, "latest": expected + 1, "created_at": created,
                "zones": zones}).encode())
        return True

    def drop_versions(self, name: str, versions: list[int]) -> None:
        with self.locked(f"name-{name}"):
            for v in versions:
                (self._name_dir(name) / f"v{v}.json").unlink(missing_ok=True)

    def delete_name(self, name: str) -> bool:
        d = self._name_dir(name)
        with self.locked(f"name-{name}"):
            rec = d / "record.json"
            if not rec.exists():
                return False
            rec.unlink()                     # the name stops existing here
            for p in d.glob("*"):
                p.unlink(missing_ok=True)
            d.rmdir()
        return True

    def names(self) -> list[str]:
        return sorted(p.parent.name for p in (self.dir / "names").glob("*/record.json"))

    # ---- pins: versions in use (never pruned) ------------------------------------------
    def pin(self, name: str, v: int, ttl_s: float) -> None:
        self._pins(name, lambda p: p.__setitem__(str(v), time.time() + ttl_s))

    def unpin(self, name: str, v: int) -> None:
        self._pins(name, lambda p: p.pop(str(v), None))

    def pinned(self, name: str) -> set[int]:
        pins = _read_json(self._name_dir(name) / "pins.json") or {}
        now = time.time()
        return {int(k) for k, until in pins.items() if until > now}

    def _pins(self, name: str, change: Callable[[dict], Any]) -> None:
        path = self._name_dir(name) / "pins.json"
        with self.locked(f"name-{name}"):
            if not path.parent.is_dir():
                return
            pins = _read_json(path) or {}
            change(pins)
            now = time.time()
            atomic_write(path, json.dumps({k: t for k, t in pins.items() if t > now}).encode())

    # ---- notices (in this process; other processes read the record each time) ---------
    def publish(self, notice: dict) -> None:
        for fn in list(self._listeners):
            fn(notice)

    def listen(self, fn: Callable[[dict], None]) -> None:
        self._listeners.append(fn)

    def healthy(self) -> bool:
        return True

    def close(self) -> None:
        pass

    # ---- start-up repair ---------------------------------------------------------------
    def _repair(self) -> None:
        for p in self.dir.glob(".tmp-*"):
            p.unlink(missing_ok=True)
        for p in self.dir.glob("m*.json"):
            mid = p.stem
            meta = _read_json(p) if CONTENT_ID.match(mid) else None
            if meta is None or not self._complete(mid, meta):
                p.unlink(missing_ok=True)
            else:
                self._metas[mid] = meta
        for p in list(self.dir.glob("m*.png")) + list(self.dir.glob("m*.cost.npy")):
            mid = p.name.split(".")[0]
            if CONTENT_ID.match(mid) and mid not in self._metas:
                p.unlink(missing_ok=True)
        for d in (self.dir / "names").glob("*"):
            for p in d.glob(".tmp-*"):
                p.unlink(missing_ok=True)
            rec = _read_json(d / "record.json")
            if rec is None:                  # a name whose first commit never landed
                for p in d.glob("*"):
                    p.unlink(missing_ok=True)
                d.rmdir()
                continue
            for p in d.glob("v*.json"):
                if p.stem[1:].isdigit() and int(p.stem[1:]) > rec["latest"]:
                    p.unlink(missing_ok=True)
