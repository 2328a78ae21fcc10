"""The baseline of ``planner bench service``: a minimal FastAPI endpoint around tcod's
A* (C), the same maps and queries. tcod's path objects are not thread-safe, so each map's
AStar sits behind a lock. Run: ``python -m planner_bench.tcod_baseline MAPDIR PORT``."""
from __future__ import annotations

import io
import math
import sys
import threading
from pathlib import Path

import numpy as np
import tcod.path
import uvicorn
from fastapi import FastAPI, File, Form, UploadFile
from PIL import Image


def _astar(blocked: np.ndarray) -> tcod.path.AStar:
    return tcod.path.AStar((~blocked).astype(np.int8), diagonal=math.sqrt(2))


def _blocked(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("L")) < 128


def build(map_dir: Path) -> FastAPI:
    app = FastAPI()
    maps = {p.stem: (_astar(_blocked(p.read_bytes())), threading.Lock())
            for p in sorted(map_dir.glob("*.png"))}

    @app.post("/plan")
    def plan(body: dict):
        astar, lock = maps[body["map"]]
        s, g = body["start"], body["goal"]
        with lock:
            path = astar.get_path(s["y"], s["x"], g["y"], g["x"])
        return {"path": [{"x": j, "y": i} for i, j in path]}

    @app.post("/plan_upload")
    def plan_upload(map: UploadFile = File(...), start: str = Form(...), goal: str = Form(...)):
        astar = _astar(_blocked(map.file.read()))
        (sx, sy), (gx, gy) = (tuple(int(v) for v in p.split(",")) for p in (start, goal))
        path = astar.get_path(sy, sx, gy, gx)
        return {"path": [{"x": j, "y": i} for i, j in path]}

    @app.get("/healthz")
    def healthz():
        return {"status": "ok"}

    return app


if __name__ == "__main__":
    uvicorn.run(build(Path(sys.argv[1])), host="127.0.0.1", port=int(sys.argv[2]),
                log_level="warning")
