"""Helpers for the API tests: an app over a temporary data directory."""
import base64
import io

import numpy as np
from fastapi.testclient import TestClient
from PIL import Image

from app.main import create_app
from app.settings import Settings
from planner_core.formats.movingai import rows_to_blocked
from tests.helpers.oracle import distances

ROWS = ["..........", "...@@@....", "...@......", "...@..@@..", "......@..."]


def client(tmp_path, **overrides) -> TestClient:
    s = Settings(data_dir=tmp_path / "data", warm_up=False, **overrides)
    return TestClient(create_app(s))


def png(arr: np.ndarray, mode="L") -> bytes:
    buf = io.BytesIO()
    Image.fromarray(arr, mode).save(buf, format="PNG")
    return buf.getvalue()


def rows_png(rows) -> bytes:
    return png(np.array([[0 if c == "@" else 255 for c in r] for r in rows], np.uint8))


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


def assert_error(r, status: int, code: str):
    assert r.status_code == status, (r.status_code, r.text[:500])
    body = r.json()
    assert set(body) == {"error"}, body
    assert body["error"]["code"] == code, body
    assert isinstance(body["error"]["message"], str) and body["error"]["message"]
    assert isinstance(body["error"]["details"], dict)
    return body["error"]


START, GOAL = {"x": 0, "y": 0}, {"x": 9, "y": 4}

BLOCKED = rows_to_blocked(ROWS)



def plan(c, **body):
    """POST /v1/plan on the small ROWS map, from START to GOAL unless told otherwise."""
    body.setdefault("map", {"format": "rows", "rows": ROWS})
    body.setdefault("start", START)
    body.setdefault("goal", GOAL)
    return c.post("/v1/plan", json=body)



def optimal_length(start=(0, 0), goal=(9, 4)):
    return distances(BLOCKED, start)[goal[1], goal[0]]

