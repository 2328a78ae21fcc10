"""PNG / PGM occupancy images, read as ROS 2's map_server (nav2_map_server) reads them.

A pixel's shade is the mean of its red, green and blue channels (a grey pixel counts its
level three times) on the image's own scale — 0–255 for 8-bit images, 0–65535 for 16-bit
ones — and in ``trinary`` mode an alpha channel is averaged in as a fourth channel (opaque =
full scale), as map_server does. The occupancy is ``occ = 1 - shade`` (``shade`` with
``negate``). Then, by ``mode``:

- ``trinary``: ``occ > occupied_thresh`` obstacle, ``occ < free_thresh`` free, else unknown;
- ``scale``: a pixel that is not fully opaque is unknown; otherwise obstacle and free as in
  trinary, and in between a cost layer: the map_server value
  ``v = rint((occ - free_thresh) / (occupied_thresh - free_thresh) · 100)`` becomes the step
  multiplier ``1 + cost_scale · v / 100`` (as for occupancy_grid values);
- ``raw``: the value ``round(shade · 255)`` is the occupancy itself, 0–100 (above 100:
  unknown), read as occupancy_grid values are: at least ``occupied_thresh · 100`` is an
  obstacle, 1 up to that a cost.

Pixels are classified through a table over the possible channel sums, computed with the
formula above in double precision, so nothing per pixel is a float. Only the PNG and PNM
decoders are tried, and the size is checked from the header before any pixel is decoded.
"""
from __future__ import annotations

import io
import math

import numpy as np
from PIL import Image

from ..errors import InvalidMap, MapTooLarge, PlanningError
from ..grid import Grid
from .limits import DEFAULT_MAX_CELLS, check_size

DECODERS = ["PNG", "PPM"]  # Pillow's PPM plugin reads PGM (P2/P5) too
MODES = ("trinary", "scale", "raw")
#: map_server's default thresholds
OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
#: step multiplier per unit of occupancy value / 100 (Nav2's cost_travel_multiplier)
DEFAULT_COST_SCALE = 2.0
#: class codes of the lookup table
_FREE, _BLOCKED, _UNKNOWN, _COST = 0, 1, 2, 3
#: the longest PNM (PGM) header read, comments included: Pillow reads one a byte at a
#: time, so a long one costs seconds
MAX_PNM_HEADER = 4096


def _check_pnm_header(data: bytes) -> None:
    """INVALID_MAP when a PNM's header (magic, width, height, maxval, and the comments
    between them) does not end within MAX_PNM_HEADER bytes."""
    if data[:1] != b"P" or data[1:2] not in (b"1", b"2", b"3", b"4", b"5", b"6"):
        return
    wanted = 2 if data[1:2] in (b"1", b"4") else 3
    k, n, head = 2, 0, data[:MAX_PNM_HEADER + 1]
    while n < wanted and k < len(head):
        c = head[k:k + 1]
        if c == b"#":
            end = head.find(b"\n", k)
            k = len(head) if end < 0 else end + 1
        elif c.isspace():
            k += 1
        else:
            while k < len(head) and not head[k:k + 1].isspace() and head[k:k + 1] != b"#":
                k += 1
            n += 1
    if n < wanted and len(data) > MAX_PNM_HEADER:
        raise InvalidMap(f"the PGM header (with its comments) is longer than "
                         f"{MAX_PNM_HEADER} bytes", {"max_header_bytes": MAX_PNM_HEADER})


def _threshold(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
            math.isfinite(v) and 0.0 <= v <= 1.0):
        raise InvalidMap(f"{name} must be a number in [0, 1]", {name: repr(v)[:40]})
    return float(v)


#: rows classified at a time, so the per-pixel temporaries stay a few megabytes
BAND_ROWS = 256


def _normalised(im: Image.Image) -> tuple[Image.Image, int]:
    """``im`` in a mode whose bands are grey or RGB, with alpha where it has transparency;
    and the full-scale value of one channel (255, or 65535 for 16-bit grey)."""
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        return im, 65535
    if im.mode == "P":
        return im.convert("RGBA" if "transparency" in im.info else "RGB"), 255
    if im.mode in ("1", "L", "RGB") and "transparency" in im.info:
        return im.convert("LA" if im.mode != "RGB" else "RGBA"), 255
    if im.mode == "1":
        return im.convert("L"), 255
    if im.mode not in ("L", "LA", "RGB", "RGBA"):
        return im.convert("RGBA" if "A" in im.getbands() else "RGB"), 255
    return im, 255


def channel_sums(im: Image.Image, top: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Per pixel of a normalised image (:func:`_normalised`), the sum of the red, green
    and blue channels (a grey level counts three times) and the alpha channel, or None."""
    dtype = np.uint16 if top == 255 else np.uint32
    a = np.asarray(im)
    if im.mode.startswith("I"):
        level = a.astype(dtype)
        t = im.info.get("transparency")
        alpha = None if not isinstance(t, int) else np.where(level == t, 0, top).astype(dtype)
        return level * 3, alpha
    if a.ndim == 2:
        return a.astype(dtype) * 3, None
    if im.mode == "LA":
        return a[..., 0].astype(dtype) * 3, a[..., 1].astype(dtype)
    rgb = a[..., 0].astype(dtype)
    rgb += a[..., 1]
    rgb += a[..., 2]
    return rgb, (a[..., 3].astype(dtype) if a.shape[2] == 4 else None)


def _table(mode: str, negate: bool, occ_th: float, free_th: float, cost_scale: float,
           top: int, with_alpha: bool) -> tuple[np.ndarray, np.ndarray]:
    """Class codes and costs for every channel sum: of 3 colour channels, or of 4 (with
    alpha, trinary)."""
    channels = 4 if with_alpha else 3
    shade = np.arange(channels * top + 1, dtype=np.float64) / channels / top
    occ = shade if negate else 1.0 - shade
    cls = np.full(shade.shape, _UNKNOWN, np.uint8)
    cost = np.ones(shade.shape)
    if mode == "raw":
        value = np.round(shade * 255.0)
        cls[value <= 100] = _COST
        cls[value == 0] = _FREE
        cls[(value >= occ_th * 100.0) & (value <= 100)] = _BLOCKED
        cost = 1.0 + cost_scale * value / 100.0
    else:
        cls[occ > occ_th] = _BLOCKED
        cls[occ < free_th] = _FREE
        if mode == "scale":
            between = cls == _UNKNOWN
            cls[between] = _COST
            span = max(occ_th - free_th, 1e-12)
            cost = 1.0 + cost_scale * np.rint((occ - free_th) / span * 100.0) / 100.0
    return cls, cost


def decode_image(data: bytes, *, negate: bool = False, occupied_thresh: float = OCCUPIED_THRESH,
                 free_thresh: float = FREE_THRESH, mode: str = "trinary",
                 cost_scale: float = DEFAULT_COST_SCALE, resolution: float | None = None,
                 origin: tuple[float, float] = (0.0, 0.0),
                 max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Decode PNG or PGM bytes into a Grid (unknown cells kept as unknown)."""
    if mode not in MODES:
        raise InvalidMap(f"image mode must be one of {', '.join(MODES)}",
                         {"mode": str(mode)[:40]})
    occ = _threshold("occupied_thresh", occupied_thresh)
    free = _threshold("free_thresh", free_thresh)
    if free > occ:
        raise InvalidMap("free_thresh must not exceed occupied_thresh",
                         {"free_thresh": free, "occupied_thresh": occ})
    _check_pnm_header(data)
    try:
        im = Image.open(io.BytesIO(data), formats=DECODERS)
        check_size(im.width, im.height, max_cells)
        im.load()
        im, top = _normalised(im)
    except PlanningError:
        raise
    except Image.DecompressionBombError as e:
        raise MapTooLarge(f"image too large: {e}", {}) from None
    except Exception as e:  # Pillow raises many types for broken files
        raise InvalidMap(f"cannot decode image: {type(e).__name__}: {str(e)[:200]}",
                         {}) from None
    with_alpha = "A" in im.getbands() or (im.mode.startswith("I") and
                                         isinstance(im.info.get("transparency"), int))
    in_sum = with_alpha and mode == "trinary"
    cls_t, cost_t = _table(mode, negate, occ, free, cost_scale, top, in_sum)
    h, w = im.height, im.width
    cls = np.empty((h, w), np.uint8)
    cost = None
    for y0 in range(0, h, BAND_ROWS):
        y1 = min(h, y0 + BAND_ROWS)
        rgb, alpha = channel_sums(im.crop((0, y0, w, y1)), top)
        index = rgb + alpha if in_sum else rgb
        band = cls_t[index]
        if alpha is not None and mode == "scale":
            band[alpha != top] = _UNKNOWN
        cls[y0:y1] = band
        costly = band == _COST
        if cost_scale > 0 and costly.any():
            if cost is None:
                cost = np.ones((h, w))
            cost[y0:y1][costly] = cost_t[index[costly]]
    unknown = cls == _UNKNOWN
    return Grid(cls == _BLOCKED, unknown=unknown if unknown.any() else None,
                cost=cost if cost is not None and (cost != 1.0).any() else None,
                resolution=resolution, origin=origin)


def encode_png(grid: Grid) -> bytes:
    """The map as a grayscale PNG, map_saver style: 0 occupied, 254 free, 205 unknown.
    zlib level 1: about three times faster than the default level for a third more
    bytes."""
    img = np.full(grid.shape, 254, np.uint8)
    if grid.unknown is not None:
        img[grid.unknown] = 205
    img[grid.blocked] = 0
    buf = io.BytesIO()
    Image.fromarray(img, "L").save(buf, format="PNG", compress_level=1)
    return buf.getvalue()
