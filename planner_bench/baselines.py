"""The peers of ``planner bench service``, served on the same stack as the service
(uvicorn with uvloop and httptools, no access log):

- ``bare``: a FastAPI endpoint that returns a fixed 50-point path — the framework's limit;
- ``tcod``: a minimal FastAPI endpoint around tcod's A* (C) on the same maps and queries
  (tcod's path objects are not thread-safe, so each map's AStar sits behind a lock).

Run: ``python -m planner_bench.baselines bare PORT`` or ``... tcod MAPDIR PORT``."""
from __future__ import annotations

import io
import math
import sys
import threading
from pathlib import Path

import numpy as np
import uvicorn
from fastapi import FastAPI, File, Form, UploadFile
from PIL import Image

#: what the bare endpoint answers: a path of 50 points, as a plan would
FIXED = {"status": "ok", "path": [{"x": i, "y": i} for i in range(50)]}


def bare() -> FastAPI:
    app = FastAPI()

    @app.post("/plan")
    async def plan(body: dict):
        return FIXED

    @app.get("/healthz")
    async def healthz():
        return {"status": "ok"}

    return app


def _astar(blocked: np.ndarray):
    import tcod.path
    return tcod.path.AStar((~blocked).astype(np.int8), diagonal=math.sqrt(2))


def _blocked(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("L")) < 128


def tcod(map_dir: Path) -> FastAPI:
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
    kind, port = sys.argv[1], int(sys.argv[-1])
    app = bare() if kind == "bare" else tcod(Path(sys.argv[2]))
    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning", access_log=False,
                loop="uvloop", http="httptools")
