"""Bundled maps: read-only, from the project's maps/ (a PNG with its JSON metadata) and
MovingAI ``.map`` directories."""
from __future__ import annotations

import json
from pathlib import Path

from planner_core import Grid
from planner_core.formats import load_map_file
from planner_core.formats.image import decode_image


def scan_bundled(dirs: list[Path]) -> dict[str, dict]:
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

def load_bundled(meta: dict, max_cells: int) -> Grid:
    path = meta["file"]
    if path.suffix == ".map":
        return load_map_file(path, max_cells)
    origin = meta.get("origin") or {"x": 0.0, "y": 0.0}
    return decode_image(path.read_bytes(), resolution=meta.get("resolution"),
                        origin=(origin["x"], origin["y"]), max_cells=max_cells)
