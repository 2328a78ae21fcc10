"""Overlay pictures (PNG, Pillow): the map, the expanded cells, the grid path, the final path,
start and goal, a title and a legend; several results in a grid of panels (at most
:data:`COLUMNS` a row) for comparisons.

A map larger than a panel is pooled to the panel's size before it is coloured (a pixel is an
obstacle, unknown or expanded when any cell under it is), so a picture of a 4096² map costs
about what one of 800² does. Panels are drawn while a deadline allows; the rest say so.
"""
from __future__ import annotations

import io
import math
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .clock import clock

FREE = (255, 255, 255)
BLOCKED = (38, 38, 46)
UNKNOWN = (176, 176, 188)
EXPANDED = (205, 225, 250)
GRID_PATH = (250, 170, 70)
START = (30, 160, 60)
GOAL = (210, 40, 40)
#: line colours of the final paths, one per panel
PALETTE = [(20, 90, 200), (200, 60, 150), (0, 150, 140), (150, 90, 20), (110, 60, 190),
           (190, 120, 0), (60, 120, 60), (120, 120, 120)]
MAX_SIDE_PX = 800    # a panel's longer side is scaled towards this many pixels
MAX_CELL_PX = 24
COLUMNS = 4


def _font(size: int):
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


def cell_px(width: int, height: int) -> float:
    """Pixels per cell: a 30x30 map gets 24 px cells; maps over 800 cells are scaled down
    so the longer side is 800 px (< 1 px per cell)."""
    side = max(width, height)
    if side > MAX_SIDE_PX:
        return MAX_SIDE_PX / side
    return int(max(1, min(MAX_CELL_PX, MAX_SIDE_PX // side)))


def _pool(mask: np.ndarray, k: int) -> np.ndarray:
    """``mask`` reduced by ``k`` in each direction: a pixel is set when any cell under it
    is."""
    h, w = mask.shape
    hp, wp = -(-h // k) * k, -(-w // k) * k
    padded = np.zeros((hp, wp), bool)
    padded[:h, :w] = mask
    return padded.reshape(hp // k, k, wp // k, k).any(axis=(1, 3))


class _Base:
    """The map's pixels at panel scale, pooled once for all the panels of a picture."""

    def __init__(self, grid):
        self.s = cell_px(grid.width, grid.height)
        self.k = max(1, math.ceil(1 / self.s)) if self.s < 1 else 1
        pool = (lambda m: m) if self.k == 1 else (lambda m: _pool(m, self.k))
        self.blocked = pool(grid.blocked)
        self.img = np.empty(self.blocked.shape + (3,), np.uint8)
        self.img[:] = FREE
        if grid.unknown is not None:
            self.img[pool(grid.unknown)] = UNKNOWN
        self.img[self.blocked] = BLOCKED
        self._pool = pool

    def with_expanded(self, expanded: np.ndarray | None) -> np.ndarray:
        """RGB pixels of the map, with the expanded cells shown."""
        if expanded is None:
            return self.img
        img = self.img.copy()
        shown = self._pool(expanded) & ~self.blocked
        img[shown & (img == FREE).all(axis=2)] = EXPANDED
        return img


def _pixels(xy: np.ndarray, s: float) -> list[tuple[float, float]]:
    """Pixel centres of path points at ``s`` pixels per cell, without repeats of one
    pixel (a long path on a scaled-down map)."""
    px = xy * s + s / 2
    if s < 1 and len(px) > 2:
        cell = np.floor(px).astype(np.int64)
        keep = np.ones(len(px), bool)
        keep[1:-1] = (cell[1:-1] != cell[:-2]).any(axis=1)
        px = px[keep]
    return list(map(tuple, px.tolist()))


def _panel(grid, base: _Base, result, colour, title: str,
           show_expanded: bool) -> Image.Image:
    s = base.s
    pixels = base.with_expanded(result.expanded_mask if (show_expanded and result) else None)
    size = (max(1, round(grid.width * s)), max(1, round(grid.height * s)))
    im = Image.fromarray(pixels, "RGB").resize(size, Image.NEAREST)
    d = ImageDraw.Draw(im)
    if s >= 8:  # faint cell lines when cells are big enough to read
        for x in range(0, im.width, int(s)):
            d.line([(x, 0), (x, im.height)], fill=(225, 225, 232))
        for y in range(0, im.height, int(s)):
            d.line([(0, y), (im.width, y)], fill=(225, 225, 232))
        blocked = np.argwhere(grid.blocked)
        for y, x in blocked:
            d.rectangle([x * s, y * s, x * s + s - 1, y * s + s - 1], fill=BLOCKED)

    def centre(p):
        return (p[0] * s + s / 2, p[1] * s + s / 2)

    if result is not None:
        gp = _pixels(result.grid_path_xy, s)
        fp = _pixels(result.path_xy, s)
        if len(gp) > 1 and result.smoothed:
            d.line(gp, fill=GRID_PATH, width=max(1, int(s) // 6))
        if len(fp) > 1:
            d.line(fp, fill=colour, width=max(2, int(s) // 3), joint="curve")
        if s >= 6:
            r = max(2, int(s) // 5)
            for p in fp[1:-1]:
                d.ellipse([p[0] - r, p[1] - r, p[0] + r, p[1] + r], fill=colour)
        r = max(5, int(s * 0.45))
        for p, c in ((result.start, START), (result.goal, GOAL)):
            x, y = centre(p)
            d.ellipse([x - r, y - r, x + r, y + r], fill=c, outline=(255, 255, 255))
    head = 26
    out = Image.new("RGB", (max(im.width, 260), im.height + head), (250, 250, 252))
    out.paste(im, (0, head))
    ImageDraw.Draw(out).text((4, 5), title, fill=(20, 20, 30), font=_font(14))
    return out


def _legend(width: int, show_expanded: bool, panels: int) -> Image.Image:
    items = [("free", FREE), ("obstacle", BLOCKED), ("unknown", UNKNOWN)]
    if show_expanded:
        items.append(("expanded", EXPANDED))
    items += [("grid path", GRID_PATH),
              ("path" if panels <= 1 else "path (a colour a panel)", PALETTE[0]),
              ("start", START), ("goal", GOAL)]
    im = Image.new("RGB", (width, 24), (250, 250, 252))
    d = ImageDraw.Draw(im)
    f = _font(12)
    x = 6
    for label, c in items:
        d.rectangle([x, 6, x + 12, 18], fill=c, outline=(120, 120, 130))
        d.text((x + 16, 6), label, fill=(40, 40, 50), font=f)
        x += 24 + int(d.textlength(label, font=f))
    return im


def _placeholder(title: str) -> Image.Image:
    out = Image.new("RGB", (260, 60), (250, 250, 252))
    ImageDraw.Draw(out).text((4, 5), title, fill=(120, 20, 20), font=_font(14))
    return out


def render_overlay(grid, results: Sequence, titles: Sequence[str] | None = None,
                   show_expanded: bool = True, deadline: float = 0.0) -> bytes:
    """PNG bytes: one panel per result (``PlanResult`` or None for a failed one), at most
    :data:`COLUMNS` to a row. Past ``deadline`` (a perf_counter value, 0 = none) the
    remaining panels are small notes saying "not drawn: time budget spent"."""
    base = _Base(grid)
    panels = []
    for i, r in enumerate(results):
        if titles is not None:
            title = titles[i]
        elif r is None:
            title = "no path"
        else:
            m = r.metrics
            title = f"{r.algorithm}: {m.length:.2f} cells, {m.expanded_nodes} expanded"
        if deadline and clock() > deadline:
            panels.append(_placeholder(f"{title[:30]}: not drawn: time budget spent"))
            continue
        panels.append(_panel(grid, base, r, PALETTE[i % len(PALETTE)], title, show_expanded))
    if not panels:
        panels.append(_panel(grid, base, None, PALETTE[0], f"{grid.width}x{grid.height}",
                             False))
    gap = 8
    rows = [panels[i:i + COLUMNS] for i in range(0, len(panels), COLUMNS)]
    w = max(sum(p.width for p in row) + gap * (len(row) - 1) for row in rows)
    legend = _legend(max(w, 420), show_expanded, len(panels))
    heights = [max(p.height for p in row) for row in rows]
    h = sum(heights) + gap * (len(rows) - 1) + legend.height
    out = Image.new("RGB", (max(w, legend.width), h), (250, 250, 252))
    y = 0
    for row, rh in zip(rows, heights):
        x = 0
        for p in row:
            out.paste(p, (x, y))
            x += p.width + gap
        y += rh + gap
    out.paste(legend, (0, h - legend.height))
    buf = io.BytesIO()
    out.save(buf, format="PNG", compress_level=1)
    return buf.getvalue()
