"""The map store: bundled maps, anonymous contents and named, versioned maps on a local
directory (:mod:`.files`) or in Redis (:mod:`.redis_store`), behind :class:`MapStore`."""
from __future__ import annotations

from pathlib import Path

from .files import FileBackend
from .maps import MAX_PAGE, PAGE, MapStore, content_id


def backend_for(url: str | None, data_dir: Path):
    """The backend of ``PLANNER_STORE_URL``: ``redis://…`` or none (the data directory)."""
    if url and url.startswith(("redis://", "rediss://", "unix://")):
        from .redis_store import RedisBackend
        return RedisBackend(url)
    if url:
        raise ValueError(f"PLANNER_STORE_URL must be redis://, rediss:// or unix://, not {url!r}")
    return FileBackend(data_dir)


__all__ = ["MAX_PAGE", "PAGE", "FileBackend", "MapStore", "backend_for", "content_id"]
