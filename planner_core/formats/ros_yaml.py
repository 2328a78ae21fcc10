"""ROS map_server YAML (``image``, ``resolution``, ``origin: [x, y, yaw]``, ``negate``,
``occupied_thresh``, ``free_thresh``, ``mode``). Read from files only: the image path is
resolved next to the YAML file, never taken from a network request."""
from __future__ import annotations

from pathlib import Path

import yaml

from ..errors import InvalidMap
from ..grid import Grid
from .image import FREE_THRESH, OCCUPIED_THRESH, decode_image
from .limits import DEFAULT_MAX_CELLS


def load_ros_yaml(path: str | Path, max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Load a ROS map YAML and its image."""
    path = Path(path)
    try:
        meta = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise InvalidMap(f"cannot read map YAML {path.name}: {e}",
                            {"path": str(path)}) from None
    if not isinstance(meta, dict) or "image" not in meta or "resolution" not in meta:
        raise InvalidMap("map YAML needs 'image' and 'resolution'",
                            {"path": str(path)})
    mode = meta.get("mode", "trinary")
    origin = meta.get("origin", [0.0, 0.0, 0.0])
    try:
        ox, oy = float(origin[0]), float(origin[1])
        image = (path.parent / str(meta["image"])).read_bytes()
    except (TypeError, ValueError, IndexError, OSError) as e:
        raise InvalidMap(f"bad map YAML {path.name}: {e}",
                            {"path": str(path)}) from None
    return decode_image(image, negate=bool(meta.get("negate", 0)),
                        occupied_thresh=meta.get("occupied_thresh", OCCUPIED_THRESH),
                        free_thresh=meta.get("free_thresh", FREE_THRESH), mode=mode,
                        resolution=float(meta["resolution"]), origin=(ox, oy),
                        max_cells=max_cells)
