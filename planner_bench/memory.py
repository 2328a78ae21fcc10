"""Peak memory of one search: the rise of the process's peak RSS (VmHWM) across one
``plan()`` on a fresh process, after the map and its per-map arrays (padded grid, move
mask, bitsets) are built. Run as ``python -m planner_bench.memory SIZE ALGORITHM``;
prints one JSON line."""
from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np


def _hwm_bytes() -> int:
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmHWM")


def probe(size: int, algorithm: str) -> dict:
    from planner_core import Grid, plan
    rng = np.random.default_rng(0)
    blocked = rng.random((size, size)) < 0.2
    blocked[:2, :2] = blocked[-2:, -2:] = False
    grid = Grid(blocked)
    plan(Grid(blocked[:64, :64]), (0, 0), (63, 63), algorithm)   # compile / load kernels
    sg = grid.search_grid()
    sg.moves(8, False)
    sg.bitsets()
    before = _hwm_bytes()
    t0 = time.perf_counter()
    res = plan(grid, (0, 0), (size - 1, size - 1), algorithm)
    dt = time.perf_counter() - t0
    peak = _hwm_bytes() - before
    cells = size * size
    return {"size": size, "algorithm": algorithm, "cells": cells, "peak_bytes": peak,
            "bytes_per_cell": peak / cells, "seconds": dt, "length": res.metrics.length,
            "expanded_nodes": res.metrics.expanded_nodes}


def measure(size: int, algorithm: str) -> dict:
    """``probe`` in a fresh interpreter, so earlier work does not hide the peak."""
    r = subprocess.run([sys.executable, "-m", "planner_bench.memory", str(size), algorithm],
                       capture_output=True, text=True, timeout=1800, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    print(json.dumps(probe(int(sys.argv[1]), sys.argv[2])))
