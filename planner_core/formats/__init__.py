"""Map readers and writers. Every reader returns a :class:`planner_core.Grid` or raises
:class:`~planner_core.errors.InvalidMap` or :class:`~planner_core.errors.MapTooLarge`.

- :mod:`.movingai` — MovingAI ``.map`` text
- :mod:`.image` — PNG / PGM with ROS map_server trinary semantics
- :mod:`.ros_yaml` — ROS map YAML + image (files only)
- :mod:`.json_maps` — the JSON ``MapInput`` encodings of the REST API
"""
from __future__ import annotations

from pathlib import Path

from ..errors import InvalidMap
from ..grid import Grid
from .image import decode_image
from .limits import DEFAULT_MAX_CELLS
from .movingai import parse_movingai


def decode_map_bytes(data: bytes, filename: str = "", max_cells: int = DEFAULT_MAX_CELLS,
                     **image_options) -> Grid:
    """Decode an uploaded map by its content: PNG, PGM or MovingAI ``.map`` text."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" or data[:2] in (b"P5", b"P2"):
        return decode_image(data, max_cells=max_cells, **image_options)
    head = data[:64].lstrip().lower()
    if head.startswith(b"type"):
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            raise InvalidMap("MovingAI map is not ASCII text",
                                {"filename": filename[:200]}) from None
        return parse_movingai(text, max_cells=max_cells)
    raise InvalidMap("unrecognised map file: expected PNG, PGM or a "
                        "MovingAI .map", {"filename": filename[:200], "bytes": len(data)})


def load_map_file(path: str | Path, max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Read a map file: ``.map``, ``.png``, ``.pgm`` or a ROS map ``.yaml``."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        from .ros_yaml import load_ros_yaml
        return load_ros_yaml(path, max_cells=max_cells)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InvalidMap(f"cannot read {path}: {e.strerror}",
                            {"path": str(path)}) from None
    return decode_map_bytes(data, path.name, max_cells=max_cells)


__all__ = ["DEFAULT_MAX_CELLS", "decode_image", "decode_map_bytes", "load_map_file",
           "parse_movingai"]
