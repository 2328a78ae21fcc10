"""``planner bench cache``: whether resident memory follows the map cache's own count. A
real server with a 256 MiB cache stores distinct random maps of one size (20% blocked),
one after another, each planned on once (A*, corner to corner), until three caches' worth
went through; its RSS (``/proc``) is read at the start and every eighth of the way, and the
cache's count from ``/metrics`` at the end. Per size: RSS growth per cached byte and the
cached bytes per map cell."""
from __future__ import annotations

import re
import shutil
import sys
import tempfile
from pathlib import Path

import httpx
import numpy as np

from .report import machine, markdown_table, write
from .service import _free_port, _png, _serve

CACHE = 256 * 2 ** 20
SIZES = (256, 1024, 2048)


def _rss_mb(pid: int) -> float:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _cache_bytes(c: httpx.Client, base: str) -> tuple[int, int]:
    text = c.get(base + "/metrics").text
    found = {k: int(float(v)) for k, v in re.findall(
        r"^(planner_map_cache_bytes|planner_map_cache_maps) (\S+)$", text, re.M)}
    return found["planner_map_cache_bytes"], found["planner_map_cache_maps"]


def _one_size(size: int, maps: int) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="bench-cache-"))
    port = _free_port()
    planner = shutil.which("planner")
    cmd = ([planner] if planner else [sys.executable, "-m", "planner_cli"]) + ["serve"]
    env = {"PLANNER_DATA_DIR": str(tmp / "data"), "PLANNER_PORT": str(port),
           "PLANNER_HOST": "127.0.0.1", "PLANNER_ACCESS_LOG": "false",
           "PLANNER_MAP_CACHE_BYTES": str(CACHE), "PLANNER_MAX_TIMEOUT_MS": "60000"}
    rng = np.random.default_rng(size)
    samples = []
    with _serve(cmd, env, port, "/readyz") as (base, proc), httpx.Client(timeout=300) as c:
        start = _rss_mb(proc.pid)
        for k in range(maps):
            b = rng.random((size, size)) < 0.2
            b[:2, :2] = b[-2:, -2:] = False
            mid = c.post(base + "/v1/maps/upload",
                         files={"map": ("m.png", _png(b))}).json()["map_id"]
            r = c.post(base + "/v1/plan", json={
                "map_id": mid, "algorithm": "astar", "start": {"x": 0, "y": 0},
                "goal": {"x": size - 1, "y": size - 1}, "options": {"timeout_ms": 60000}})
            if r.status_code not in (200, 422):
                raise RuntimeError(f"plan answered {r.status_code}: {r.text[:200]}")
            if (k + 1) % max(1, maps // 8) == 0:
                samples.append(round(_rss_mb(proc.pid), 1))
        cached, held = _cache_bytes(c, base)
        end = _rss_mb(proc.pid)
    shutil.rmtree(tmp, ignore_errors=True)
    return {"size": size, "maps": maps, "rss_start_mb": start, "rss_end_mb": end,
            "rss_samples_mb": samples, "cache_bytes": cached, "cache_maps": held,
            "rss_per_cached_byte": (end - start) * 2 ** 20 / max(cached, 1),
            "cached_bytes_per_cell": cached / max(held * size * size, 1)}


def run(out: Path, movingai: Path, queries: int | None = None, quick: bool = False) -> int:
    rows, results = [], []
    for size in SIZES[:2] if quick else SIZES:
        maps = min(400, max(48, 3 * CACHE // (size * size * 4)))   # the cache 3 times over
        res = _one_size(size, maps // 2 if quick else maps)
        results.append(res)
        print(res, flush=True)
        rows.append([f"{size}²", res["maps"], res["rss_start_mb"], res["rss_end_mb"],
                     res["cache_bytes"] / 2 ** 20, res["cache_maps"],
                     res["rss_per_cached_byte"], res["cached_bytes_per_cell"],
                     " ".join(f"{x:.0f}" for x in res["rss_samples_mb"])])
    md = "\n".join([
        "## Map cache: resident memory against the cache's count (256 MiB cache)", "",
        markdown_table(["map", "maps stored", "RSS start MB", "RSS end MB", "cache MB",
                        "maps cached", "RSS per cached byte", "cached bytes per cell",
                        "RSS every eighth (MB)"], rows)])
    write(out, "cache", {"machine": machine(), "results": results}, md)
    return 0
