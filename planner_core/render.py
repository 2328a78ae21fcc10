"""Overlay pictures (PNG, Pillow): the map, the expanded cells, the grid path, the final path,
start and goal, a title and a legend; several results side by side for comparisons."""
from __future__ import annotations

import io
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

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


def _map_image(grid, expanded: np.ndarray | None) -> np.ndarray:
    img = np.empty(grid.shape + (3,), np.uint8)
    img[:] = FREE
    if expanded is not None:
        img[expanded & ~grid.blocked] = EXPANDED
    if grid.unknown is not None:
        img[grid.unknown] = UNKNOWN
    img[grid.blocked] = BLOCKED
    return img


def _panel(grid, result, colour, title: str, show_expanded: bool) -> Image.Image:
    s = cell_px(grid.width, grid.height)
    base = _map_image(grid, result.expanded_mask if (show_expanded and result) else None)
    size = (max(1, round(grid.width * s)), max(1, round(grid.height * s)))
    im = Image.fromarray(base, "RGB").resize(size, Image.NEAREST if s >= 1 else Image.BOX)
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
        gp = [centre(p) for p in result.grid_path]
        fp = [centre(p) for p in result.path]
        if len(gp) > 1 and result.grid_path != result.path:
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


def _legend(width: int, show_expanded: bool) -> Image.Image:
    items = [("free", FREE), ("obstacle", BLOCKED), ("unknown", UNKNOWN)]
    if show_expanded:
        items.append(("expanded", EXPANDED))
    items += [("grid path", GRID_PATH), ("start", START), ("goal", GOAL)]
    im = Image.new("RGB", (width, 24), (250, 250, 252))
    d = ImageDraw.Draw(im)
    f = _font(12)
    x = 6
    for label, c in items:
        d.rectangle([x, 6, x + 12, 18], fill=c, outline=(120, 120, 130))
        d.text((x + 16, 6), label, fill=(40, 40, 50), font=f)
        x += 24 + int(d.textlength(label, font=f))
    return im


def render_overlay(grid, results: Sequence, titles: Sequence[str] | None = None,
                   show_expanded: bool = True) -> bytes:
    """PNG bytes: one panel per result (``PlanResult`` or None for a failed one)."""
    panels = []
    for i, r in enumerate(results):
        if titles is not None:
            title = titles[i]
        elif r is None:
            title = "no path"
        else:
            m = r.metrics
            title = f"{r.algorithm}: {m.length:.2f} cells, {m.expanded_nodes} expanded"
        panels.append(_panel(grid, r, PALETTE[i % len(PALETTE)], title, show_expanded))
    if not panels:
        panels.append(_panel(grid, None, PALETTE[0], f"{grid.width}x{grid.height}", False))
    gap = 8
    w = sum(p.width for p in panels) + gap * (len(panels) - 1)
    legend = _legend(max(w, 420), show_expanded)
    h = max(p.height for p in panels) + legend.height
    out = Image.new("RGB", (max(w, legend.width), h), (250, 250, 252))
    x = 0
    for p in panels:
        out.paste(p, (x, 0))
        x += p.width + gap
    out.paste(legend, (0, h - legend.height))
    buf = io.BytesIO()
    out.save(buf, format="PNG", compress_level=3)
    return buf.getvalue()
