"""MovingAI ``.map`` text (Sturtevant 2012): header ``type``/``height``/``width``/``map``,
then one character a cell. ``.`` ``G`` ``S`` are passable; ``@`` ``O`` ``T`` ``W`` blocked."""
from __future__ import annotations

import numpy as np

from ..errors import InvalidMap
from ..grid import Grid
from .limits import DEFAULT_MAX_CELLS, check_size

FREE = ".GS"
BLOCKED = "@OTW"
_LUT = np.full(256, 2, np.uint8)          # 2 = not a map character
for _c in FREE:
    _LUT[ord(_c)] = 0
for _c in BLOCKED:
    _LUT[ord(_c)] = 1


def rows_to_blocked(rows: list[str], max_cells: int = DEFAULT_MAX_CELLS) -> np.ndarray:
    """Bool ``[row, col]`` obstacle mask of equal-length rows of map characters."""
    if not rows:
        raise InvalidMap("the map has no rows", {})
    width = len(rows[0])
    check_size(width, len(rows), max_cells)
    for i, r in enumerate(rows):
        if len(r) != width:
            raise InvalidMap(f"row {i} has {len(r)} cells, row 0 has {width}",
                                {"row": i, "length": len(r), "expected": width})
    try:
        raw = "".join(rows).encode("ascii")
    except UnicodeEncodeError:
        raise InvalidMap("map rows must be ASCII map characters", {}) from None
    codes = _LUT[np.frombuffer(raw, np.uint8)].reshape(len(rows), width)
    bad = np.argwhere(codes == 2)
    if len(bad):
        y, x = (int(v) for v in bad[0])
        raise InvalidMap(f"unknown map character {rows[y][x]!r} at ({x}, {y})",
                            {"x": x, "y": y, "allowed": FREE + BLOCKED})
    return codes == 1


def parse_movingai(text: str, max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Parse MovingAI map text into a Grid."""
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise InvalidMap(f"bad MovingAI header line {i + 1}",
                                {"line": lines[i][:80]})
        i += 1
    if i == len(lines):
        raise InvalidMap("MovingAI map has no 'map' line", {})
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InvalidMap("MovingAI header needs integer height and width",
                            {"header": {k: v[:20] for k, v in header.items()}}) from None
    check_size(width, height, max_cells)
    rows = [ln.rstrip("\r") for ln in lines[i + 1:i + 1 + height]]
    if len(rows) != height:
        raise InvalidMap(f"header says {height} rows, found {len(rows)}",
                            {"height": height, "rows": len(rows)})
    blocked = rows_to_blocked(rows, max_cells)
    if blocked.shape[1] != width:
        raise InvalidMap(f"header says width {width}, rows have "
                            f"{blocked.shape[1]}", {"width": width, "found": blocked.shape[1]})
    return Grid(blocked)


def format_movingai(grid: Grid) -> str:
    """MovingAI text of ``grid`` (unknown cells written as blocked)."""
    b = grid.impassable()
    rows = ["".join("@" if v else "." for v in row) for row in b]
    return f"type octile\nheight {grid.height}\nwidth {grid.width}\nmap\n" + "\n".join(rows) + "\n"


def parse_scen(text: str) -> list[tuple[tuple[int, int], tuple[int, int], float]]:
    """MovingAI scenario rows (``version 1`` then tab-separated bucket, map, width, height,
    start x, start y, goal x, goal y, optimal length): ``[(start, goal, optimal)]``."""
    out = []
    for i, line in enumerate(text.splitlines()):
        f = line.split("\t")
        if i == 0 and line.lower().startswith("version"):
            continue
        if len(f) < 9:
            if line.strip():
                raise InvalidMap(f"bad scenario line {i + 1}", {"line": line[:80]})
            continue
        try:
            out.append(((int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8])))
        except ValueError:
            raise InvalidMap(f"bad scenario line {i + 1}", {"line": line[:80]}) from None
    return out
