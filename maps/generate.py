"""Seeded, deterministic generator of the bundled maps (PNG + JSON metadata).

The paper's maps are not published; these are maps of the same kinds as its Figure 5:
a 30x30 irregular outdoor scene, a 60x60 indoor maze of rooms and corridors, a 100x100
array-like scene (rows of solar panels), and a 300x200 warehouse for the dispatcher use
case. Resolution 1 m/cell. Starts and goals are the paper's, converted from its 1-based
indices to our 0-based cells: (2,2) -> (1,1), (28,28) -> (27,27), (58,58) -> (57,57),
(99,99) -> (98,98).

    python maps/generate.py [--out DIR]     # rewrites the committed maps byte for byte
"""
from __future__ import annotations

import argparse
import io
import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image
from scipy.ndimage import label

HERE = Path(__file__).resolve().parent


def _connected(blocked: np.ndarray, a, b) -> bool:
    """Are cells a and b (x, y) in one 4-connected free component (a path exists then
    under every movement model)?"""
    lab, _ = label(~blocked)
    return lab[a[1], a[0]] != 0 and lab[a[1], a[0]] == lab[b[1], b[0]]


def _clear(blocked: np.ndarray, p, r: int = 1) -> None:
    x, y = p
    blocked[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1] = False


def outdoor_30(rng: np.random.Generator) -> np.ndarray:
    """Irregular outdoor scene: rocks, bushes and tree clumps as random blobs."""
    h = w = 30
    yy, xx = np.mgrid[0:h, 0:w]
    blocked = np.zeros((h, w), bool)
    for _ in range(16):
        cx, cy = rng.uniform(2, w - 2), rng.uniform(2, h - 2)
        rx, ry = rng.uniform(0.8, 3.2), rng.uniform(0.8, 3.2)
        theta = rng.uniform(0, np.pi)
        c, s = np.cos(theta), np.sin(theta)
        u = ((xx - cx) * c + (yy - cy) * s) / rx
        v = (-(xx - cx) * s + (yy - cy) * c) / ry
        wobble = 1 + 0.35 * np.sin(3 * np.arctan2(v, u) + rng.uniform(0, 6.28))
        blocked |= u * u + v * v <= wobble
    blocked |= rng.random((h, w)) < 0.03          # scattered single trees
    return blocked


def maze_60(rng: np.random.Generator) -> np.ndarray:
    """Structured indoor map: a maze of corridors (2 cells wide) between 1-cell walls, with a
    few rooms knocked through."""
    n = 20                       # 20x20 maze cells of 3x3 map cells
    h = w = 60
    blocked = np.ones((h, w), bool)
    seen = np.zeros((n, n), bool)
    stack = [(0, 0)]
    seen[0, 0] = True

    def open_cell(i, j):
        blocked[3 * i:3 * i + 2, 3 * j:3 * j + 2] = False

    open_cell(0, 0)
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < n and 0 <= j + dj < n and not seen[i + di, j + dj]]
        if not nbrs:
            stack.pop()
            continue
        ni, nj = nbrs[rng.integers(len(nbrs))]
        seen[ni, nj] = True
        open_cell(ni, nj)
        # knock the wall between (i, j) and (ni, nj)
        blocked[min(3 * i, 3 * ni):max(3 * i, 3 * ni) + 2,
                min(3 * j, 3 * nj):max(3 * j, 3 * nj) + 2] = False
        stack.append((ni, nj))
    for _ in range(5):           # rooms
        i, j = rng.integers(0, n - 3, size=2)
        blocked[3 * i:3 * i + 8, 3 * j:3 * j + 8] = False
    for _ in range(25):          # extra doors, so there is more than one way
        i, j = rng.integers(0, n - 1, size=2)
        if rng.random() < 0.5:
            blocked[3 * i:3 * i + 2, 3 * j + 2] = False
        else:
            blocked[3 * i + 2, 3 * j:3 * j + 2] = False
    return blocked


def solar_100(rng: np.random.Generator) -> np.ndarray:
    """Array-like scene: rows of solar panels (2 cells deep) in blocks, with service
    roads, a few gaps and some inverters and poles."""
    h = w = 100
    blocked = np.zeros((h, w), bool)
    for by in range(4, 96, 5):
        for bx0, bx1 in ((4, 30), (34, 64), (68, 96)):
            x0 = bx0 + int(rng.integers(0, 2))
            x1 = bx1 - int(rng.integers(0, 2))
            blocked[by:by + 2, x0:x1] = True
            for _ in range(int(rng.integers(0, 2))):     # maintenance gap
                gx = int(rng.integers(x0 + 2, x1 - 2))
                blocked[by:by + 2, gx:gx + 1] = False
    for _ in range(18):                                   # inverters, poles
        x, y = rng.integers(2, 98, size=2)
        blocked[y:y + 2, x:x + 2] = True
    return blocked


def warehouse_300x200(rng: np.random.Generator) -> np.ndarray:
    """Warehouse floor for the dispatcher use case: rack rows (2 deep) in aisles of 2-3
    cells, cross aisles, outer walls with dock doors, pillars, and a charging area."""
    h, w = 200, 300
    blocked = np.zeros((h, w), bool)
    blocked[0, :] = blocked[-1, :] = blocked[:, 0] = blocked[:, -1] = True
    for x in range(20, 281, 20):                          # dock doors in the top wall
        blocked[0, x:x + 6] = False
    zones = [(20, 95, 20, 140), (20, 95, 160, 280), (110, 185, 20, 140), (110, 185, 160, 280)]
    for y0, y1, x0, x1 in zones:
        y = y0
        while y + 2 <= y1:
            blocked[y:y + 2, x0:x1] = True
            for cx in range(x0 + 28, x1 - 4, 30):         # cross aisles
                blocked[y:y + 2, cx:cx + 3] = False
            y += 2 + int(rng.integers(2, 4))
    for x in range(10, 291, 25):                          # pillars on the main aisle
        for y in (102, 150):
            blocked[y:y + 2, x:x + 2] = True
    blocked[188:196, 230:290:6] = True                    # charging stations
    return blocked


#: id -> (builder, seed, start, goal, name, description)
MAPS = {
    "paper-outdoor-30": (outdoor_30, 30, (1, 1), (27, 27), "Outdoor 30x30",
                         "Irregular outdoor scene (rocks, bushes, trees), the paper's 30x30 kind"),
    "paper-maze-60": (maze_60, 60, (1, 1), (57, 57), "Indoor maze 60x60",
                      "Structured indoor map of corridors and rooms, the paper's 60x60 kind"),
    "paper-solar-100": (solar_100, 100, (1, 1), (98, 98), "Solar farm 100x100",
                        "Array-like scene: rows of solar panels, the paper's 100x100 kind"),
    "warehouse-300x200": (warehouse_300x200, 300, (3, 3), (296, 196), "Warehouse 300x200",
                          "Warehouse floor: rack rows, aisles, dock doors, charging area"),
}


def build(map_id: str) -> tuple[np.ndarray, dict]:
    """The map's blocked mask and metadata; re-seeds deterministically until start and goal
    are connected."""
    builder, seed, start, goal, name, desc = MAPS[map_id]
    for k in range(100):
        blocked = builder(np.random.default_rng(seed + 1000 * k))
        _clear(blocked, start)
        _clear(blocked, goal)
        if _connected(blocked, start, goal):
            break
    else:
        raise RuntimeError(f"{map_id}: no connected layout")
    meta = {"id": map_id, "name": name, "description": desc, "image": f"{map_id}.png",
            "resolution": 1.0, "origin": {"x": 0.0, "y": 0.0},
            "start": {"x": start[0], "y": start[1]}, "goal": {"x": goal[0], "y": goal[1]},
            "paper_indices_1based": {"start": [start[0] + 1, start[1] + 1],
                                     "goal": [goal[0] + 1, goal[1] + 1]},
            "seed": seed + 1000 * k, "generator": "maps/generate.py"}
    return blocked, meta


def png_bytes(blocked: np.ndarray) -> bytes:
    img = np.where(blocked, 0, 254).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(img, "L").save(buf, format="PNG", optimize=False, compress_level=9)
    return buf.getvalue()


def write_all(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for mid in MAPS:
        blocked, meta = build(mid)
        (out / f"{mid}.png").write_bytes(png_bytes(blocked))
        (out / f"{mid}.json").write_text(json.dumps(meta, indent=1) + "\n")
        written += [out / f"{mid}.png", out / f"{mid}.json"]
    return written


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=HERE)
    args = p.parse_args(argv)
    for f in write_all(args.out):
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
