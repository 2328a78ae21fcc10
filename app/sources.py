"""Where a request's map comes from (inline JSON, a stored or bundled map, an uploaded
file) and how it becomes a grid: looked up in the map store, or decoded within the
service's map limits (large images a few at a time)."""
from __future__ import annotations

import threading
from dataclasses import dataclass, field

from planner_core import Grid
from planner_core.formats import decode_map_bytes
from planner_core.formats.json_maps import grid_from_input

from .settings import Settings
from .store import MapStore

#: maps up to this many cells are planned on the event loop: a thread hand-off costs more
#: than such a plan, which stays under a few ms whatever the algorithm
INLINE_CELLS = 64 * 64


@dataclass
class MapSource:
    """Where a request's map comes from: inline JSON, a map id, or an uploaded file (bytes,
    with its image options and the frame to put it in)."""
    inline: dict | None = None
    map_id: str | None = None
    upload: bytes | None = None
    filename: str = ""
    image_options: dict = field(default_factory=dict)
    frame: dict = field(default_factory=dict)
    #: set when the map is resolved: the version planned on (``name@3``), for a named map
    version: str | None = None

    @classmethod
    def of(cls, req) -> "MapSource":
        """The map of a JSON request (``map`` or ``map_id``)."""
        inline = None if req.map is None else req.map.model_dump(exclude_none=True)
        return cls(inline=inline, map_id=req.map_id)


class MapResolver:
    """Turns map sources into grids for one app."""

    def __init__(self, store: MapStore, settings: Settings):
        self.store, self.max_cells = store, settings.max_cells
        #: large images decoded at once (decoding needs a few bytes per pixel)
        self.decodes = threading.BoundedSemaphore(settings.max_concurrent_decodes)

    def is_small(self, req) -> bool:
        """True when a JSON request's map (``map`` or ``map_id``) is known to be small
        enough to plan inline, from its model alone (nothing decoded or copied: this runs
        on the event loop). A named map is never planned inline: finding its latest
        version asks the store's backend (Redis, files), and no I/O runs on the loop."""
        if req.map_id is not None:
            if self.store.kind_or_none(req.map_id) not in ("bundled", "content"):
                return False
            g = self.store.cached(req.map_id)
            return g is not None and g.width * g.height <= INLINE_CELLS
        rows = getattr(req.map, "rows", None) or getattr(req.map, "cells", None)
        return bool(rows) and len(rows) * len(rows[0]) <= INLINE_CELLS

    def resolve(self, src: MapSource) -> Grid:
        """The grid of ``src``; a named map's version is noted in ``src.version``."""
        if src.map_id is not None:
            grid, label = self.store.resolve(src.map_id)
            if label != src.map_id or "@" in label:
                src.version = label
            return grid
        if src.upload is not None:
            with self.decodes:
                grid = decode_map_bytes(src.upload, src.filename, max_cells=self.max_cells,
                                        **src.image_options)
            return grid.with_frame(**src.frame) if src.frame else grid
        if src.inline.get("format") == "png_base64":
            with self.decodes:
                return grid_from_input(src.inline, max_cells=self.max_cells)
        return grid_from_input(src.inline, max_cells=self.max_cells)
