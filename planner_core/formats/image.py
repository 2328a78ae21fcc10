"""PNG / PGM occupancy images with ROS map_server ``trinary`` semantics.

A pixel's lightness ``v`` in [0, 1] is the mean of its colour channels; its occupancy is
``p = 1 - v`` (or ``v`` with ``negate``). ``p > occupied_thresh`` is an obstacle,
``p < free_thresh`` free, anything between unknown (``mode="trinary"``) or free with the
step multiplier ``1 + cost_scale · p`` (``mode="scale"``, a cost layer); a fully
transparent pixel is unknown.
Only the PNG and PNM decoders are tried, and the size is checked from the header before
any pixel is decoded.
"""
from __future__ import annotations

import io
import math

import numpy as np
from PIL import Image

from ..errors import PlanningError
from ..grid import Grid
from .limits import DEFAULT_MAX_CELLS, check_size

DECODERS = ["PNG", "PPM"]  # Pillow's PPM plugin reads PGM (P2/P5) too
MODES = ("trinary", "scale")
#: step multiplier per unit of occupancy in scale mode (Nav2's cost_travel_multiplier)
DEFAULT_COST_SCALE = 2.0


def _threshold(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
            math.isfinite(v) and 0.0 <= v <= 1.0):
        raise PlanningError("INVALID_MAP", f"{name} must be a number in [0, 1]",
                            {name: repr(v)[:40]})
    return float(v)


def lightness(im: Image.Image) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-pixel lightness in [0, 1] and, when the image has alpha, the alpha mask (bool,
    True = opaque)."""
    alpha = None
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        a = np.asarray(im, dtype=np.float64)
        return a / (65535.0 if a.max(initial=0) > 255 else 255.0), None
    if "A" in im.getbands() or "transparency" in im.info:
        rgba = np.asarray(im.convert("RGBA"), dtype=np.float64)
        alpha = rgba[..., 3] > 0
        return rgba[..., :3].mean(axis=2) / 255.0, alpha
    if im.mode in ("1", "L"):
        return np.asarray(im.convert("L"), dtype=np.float64) / 255.0, None
    return np.asarray(im.convert("RGB"), dtype=np.float64).mean(axis=2) / 255.0, None


def decode_image(data: bytes, *, negate: bool = False, occupied_thresh: float = 0.65,
                 free_thresh: float = 0.196, mode: str = "trinary",
                 cost_scale: float = DEFAULT_COST_SCALE, resolution: float | None = None,
                 origin: tuple[float, float] = (0.0, 0.0),
                 max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Decode PNG or PGM bytes into a Grid (unknown cells kept as unknown)."""
    if mode not in MODES:
        raise PlanningError("INVALID_MAP", f"image mode must be one of {', '.join(MODES)}",
                            {"mode": str(mode)[:40]})
    occ = _threshold("occupied_thresh", occupied_thresh)
    free = _threshold("free_thresh", free_thresh)
    if free > occ:
        raise PlanningError("INVALID_MAP", "free_thresh must not exceed occupied_thresh",
                            {"free_thresh": free, "occupied_thresh": occ})
    try:
        im = Image.open(io.BytesIO(data), formats=DECODERS)
        check_size(im.width, im.height, max_cells)
        im.load()
        if im.mode == "L" and "transparency" not in im.info:
            # 8-bit grey: classify the 256 levels once with the formula below, then look up
            levels = _classify((np.arange(256) / 255.0).reshape(1, 256), None, negate, occ,
                               free, mode, cost_scale, None, (0.0, 0.0))
            return _lookup(levels, np.asarray(im), resolution, origin)
        v, opaque = lightness(im)
    except PlanningError:
        raise
    except Image.DecompressionBombError as e:
        raise PlanningError("MAP_TOO_LARGE", f"image too large: {e}", {}) from None
    except Exception as e:  # Pillow raises many types for broken files
        raise PlanningError("INVALID_MAP", f"cannot decode image: {type(e).__name__}: "
                            f"{str(e)[:200]}", {}) from None
    return _classify(v, opaque, negate, occ, free, mode, cost_scale, resolution, origin)


def _classify(v, opaque, negate, occ, free, mode, cost_scale, resolution, origin) -> Grid:
    """The Grid of lightness values ``v`` (any shape) under the map_server rules."""
    p = v if negate else 1.0 - v
    blocked = p > occ
    between = ~blocked & ~(p < free)
    cost = None
    if mode == "scale":
        unknown = np.zeros_like(blocked)
        if cost_scale > 0 and between.any():
            cost = np.where(between, 1.0 + cost_scale * p, 1.0)
    else:
        unknown = between
    if opaque is not None:
        unknown |= ~opaque
        blocked &= opaque
        if cost is not None:
            cost[~opaque] = 1.0
    return Grid(blocked, unknown=unknown if unknown.any() else None, cost=cost,
                resolution=resolution, origin=origin)


def _lookup(levels: Grid, img: np.ndarray, resolution, origin) -> Grid:
    """Apply a per-level classification (a 1x256 Grid) to an 8-bit image."""
    blocked = levels.blocked[0][img]
    unknown = None if levels.unknown is None else levels.unknown[0][img]
    cost = None if levels.cost is None else levels.cost[0][img]
    return Grid(blocked, unknown=unknown if unknown is not None and unknown.any() else None,
                cost=cost if cost is not None and (cost != 1.0).any() else None,
                resolution=resolution, origin=origin)


def encode_png(grid: Grid) -> bytes:
    """The map as a grayscale PNG, map_saver style: 0 occupied, 254 free, 205 unknown."""
    img = np.full(grid.shape, 254, np.uint8)
    if grid.unknown is not None:
        img[grid.unknown] = 205
    img[grid.blocked] = 0
    buf = io.BytesIO()
    Image.fromarray(img, "L").save(buf, format="PNG", optimize=False)
    return buf.getvalue()
