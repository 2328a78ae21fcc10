"""ROS map_server map YAML (``image``, ``resolution``, ``origin: [x, y, yaw]``, ``negate``,
``occupied_thresh``, ``free_thresh``, ``mode``) with its image, read and written.

A YAML file's image path is resolved next to the file; a YAML received over the network
(a multipart upload's ``map_yaml``) comes with its image in the same request and its
``image`` entry is ignored, never opened. The origin's yaw is honoured (the Grid's world
transform rotates by it).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .. import numbers
from ..errors import InvalidMap
from ..grid import Grid
from .image import FREE_THRESH, MODES, OCCUPIED_THRESH, decode_image
from .limits import DEFAULT_MAX_CELLS

#: a map YAML larger than this is not a map YAML
MAX_YAML_BYTES = 64 * 1024


@dataclass(frozen=True)
class RosMapMeta:
    """What a map YAML says."""
    image: str
    resolution: float
    origin: tuple[float, float]
    yaw: float = 0.0
    negate: bool = False
    occupied_thresh: float = OCCUPIED_THRESH
    free_thresh: float = FREE_THRESH
    mode: str = "trinary"

    def image_options(self) -> dict:
        return {"negate": self.negate, "occupied_thresh": self.occupied_thresh,
                "free_thresh": self.free_thresh, "mode": self.mode}


#: a map YAML is a flat mapping with one list (origin): deeper nesting is refused
MAX_YAML_DEPTH = 4


class _FlatLoader(yaml.SafeLoader):
    """YAML's safe loader without aliases (``*a``: a few hundred bytes of them can expand
    to gigabytes, the "billion laughs") and with at most :data:`MAX_YAML_DEPTH` levels, so
    what it builds is bounded by the text's size."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            raise yaml.composer.ComposerError(None, None, "aliases are not allowed in a map "
                                              "YAML", self.peek_event().start_mark)
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(None, None, "nested too deeply for a map "
                                                  "YAML", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


# YAML 1.1 (PyYAML's) takes a float only with a dot: ``5e-2`` would be a string. map_server
# (yaml-cpp) reads it as a number, as YAML 1.2 does: so does this loader, for every field
_FlatLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _short(v) -> str:
    """A bounded description of a YAML value (its repr could be huge)."""
    if isinstance(v, (dict, list)):
        return f"a {type(v).__name__} of {len(v)} items"
    return repr(v)[:40] if not isinstance(v, (str, bytes)) else repr(v[:40])


def _finite(v, name: str, field: str) -> float:
    """``v`` through the one number parser, or INVALID_MAP naming the field."""
    def refuse(f: str, value, reason: str) -> InvalidMap:
        return InvalidMap(f"{name}: {f} {reason}", {"field": f, "value": _short(value),
                                                    "reason": reason})
    return numbers.number(v, field, refuse=refuse)


def parse_ros_yaml(text: str | bytes, name: str = "map.yaml") -> RosMapMeta:
    """Read a map YAML's fields (INVALID_MAP naming the field when one is wrong)."""
    if len(text) > MAX_YAML_BYTES:
        raise InvalidMap(f"{name} is larger than {MAX_YAML_BYTES} bytes: not a map YAML",
                         {"bytes": len(text)})
    try:
        meta = yaml.load(text, Loader=_FlatLoader)
    except (yaml.YAMLError, ValueError, RecursionError) as e:   # ValueError: a 5000-digit int
        raise InvalidMap(f"cannot parse {name}: {str(e)[:200]}", {"file": name}) from None
    if not isinstance(meta, dict) or "resolution" not in meta:
        raise InvalidMap(f"{name} needs at least 'resolution' (and 'origin')", {"file": name})

    def number(key, default=None):
        return _finite(meta.get(key, default), name, key)

    origin = meta.get("origin", [0.0, 0.0, 0.0])
    # map_server reads exactly three numbers (a shorter list is an error there too)
    if not isinstance(origin, list) or len(origin) != 3:
        raise InvalidMap(f"{name}: origin must be [x, y, yaw], three numbers (metres, "
                         "metres, radians)", {"field": "origin", "value": _short(origin)})
    origin = [_finite(v, name, "origin") for v in origin]
    mode = meta.get("mode", "trinary")
    if not isinstance(mode, str) or mode not in MODES:
        raise InvalidMap(f"{name}: mode must be one of {', '.join(MODES)}",
                         {"field": "mode", "value": _short(mode)})
    negate = meta.get("negate", 0)
    if not isinstance(negate, (bool, int)) or negate not in (0, 1):
        raise InvalidMap(f"{name}: negate must be 0 or 1", {"field": "negate"})
    image = meta.get("image", "")
    if not isinstance(image, str):
        raise InvalidMap(f"{name}: image must be a file name", {"field": "image",
                                                                "value": _short(image)})
    return RosMapMeta(image=image, resolution=number("resolution"),
                      origin=(origin[0], origin[1]), yaw=origin[2],
                      negate=bool(negate),
                      occupied_thresh=number("occupied_thresh", OCCUPIED_THRESH),
                      free_thresh=number("free_thresh", FREE_THRESH), mode=mode)


def decode_with_meta(image: bytes, meta: RosMapMeta,
                     max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """The image read as the YAML says, in the YAML's frame."""
    grid = decode_image(image, resolution=meta.resolution, origin=meta.origin,
                        max_cells=max_cells, **meta.image_options())
    return grid.with_frame(yaw=meta.yaw) if meta.yaw else grid


def load_ros_yaml(path: str | Path, max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Load a ROS map YAML and its image (next to it)."""
    path = Path(path)
    try:
        meta = parse_ros_yaml(path.read_bytes(), path.name)
        image = (path.parent / meta.image).read_bytes()
    except OSError as e:
        raise InvalidMap(f"cannot read {path.name} or its image: {e.strerror}",
                         {"path": str(path)}) from None
    return decode_with_meta(image, meta, max_cells)


def save_ros_map(grid: Grid, stem: str | Path, *, mode: str = "trinary", negate: bool = False,
                 occupied_thresh: float = OCCUPIED_THRESH,
                 free_thresh: float = FREE_THRESH) -> tuple[Path, Path]:
    """Write ``stem.pgm`` and ``stem.yaml`` as map_saver would, so that map_server (and
    :func:`load_ros_yaml`) read ``grid`` back: obstacles, free and unknown cells and, in
    ``scale`` and ``raw`` modes, its cost layer (multipliers of ``1 + 2 · v / 100``, v the
    occupancy value; ``raw`` keeps whole values). Returns the two paths."""
    if mode not in MODES:
        raise InvalidMap(f"mode must be one of {', '.join(MODES)}", {"mode": mode})
    stem = Path(stem)
    occ = np.zeros(grid.shape)                       # occupancy in [0, 1] per cell
    occ[grid.blocked] = 1.0
    if mode == "raw":
        value = np.zeros(grid.shape)
        if grid.cost is not None:     # below the obstacle threshold, or it reads as one
            top = math.ceil(occupied_thresh * 100.0) - 1
            value = np.clip(np.rint((grid.cost - 1.0) * 50.0), 0, top)
        value[grid.blocked] = 100
        if grid.unknown is not None:
            value[grid.unknown] = 255
        pixels = value.astype(np.uint8)
        if negate:
            raise InvalidMap("raw mode is written without negate", {"mode": mode})
    else:
        if mode == "scale" and grid.cost is not None:
            v = np.clip((grid.cost - 1.0) * 50.0, 0, 100) / 100.0    # the map_server value
            graded = ~grid.blocked & (grid.cost > 1.0)
            occ[graded] = free_thresh + v[graded] * (occupied_thresh - free_thresh)
        if grid.unknown is not None:
            occ[grid.unknown] = (occupied_thresh + free_thresh) / 2.0
        shade = occ if negate else 1.0 - occ
        pixels = np.clip(np.rint(shade * 255.0), 0, 255).astype(np.uint8)
        if mode == "scale" and grid.unknown is not None:
            pixels = np.stack([pixels, np.where(grid.unknown, 0, 255).astype(np.uint8)], -1)
    pgm = stem.with_suffix(".png" if pixels.ndim == 3 else ".pgm")
    from PIL import Image
    Image.fromarray(pixels, "LA" if pixels.ndim == 3 else "L").save(pgm)
    doc = {"image": pgm.name, "mode": mode, "resolution": grid.resolution or 1.0,
           "origin": [grid.origin[0], grid.origin[1], grid.yaw], "negate": int(negate),
           "occupied_thresh": occupied_thresh, "free_thresh": free_thresh}
    yml = stem.with_suffix(".yaml")
    yml.write_text(yaml.safe_dump(doc, sort_keys=False))
    return pgm, yml
