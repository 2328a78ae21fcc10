"""The benchmarks run end to end at a small size (their numbers are for docs, not asserts
on speed: machines here are shared and noisy)."""
import json
import re
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def bench(tmp_path, *args):
    r = subprocess.run([sys.executable, "-m", "planner_cli", "bench", *args, "--quick",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def test_bench_peers_small(tmp_path, movingai_dir):
    out = bench(tmp_path, "peers", "--queries", "3", "--movingai", str(movingai_dir))
    data = json.loads((tmp_path / "peers.json").read_text())
    for name, m in data["maps"].items():
        rows = m["rows"]
        for label in ("astar", "jps", "dijkstra", "bidirectional_astar",
                      "tcod.path.AStar (C)", "pyastar2d (C++)"):
            assert rows[label]["optimal_lengths"] == rows[label]["queries"] == 3, (name, label)
        assert rows["theta_star"]["mean_excess_cells"] <= 1e-9
        assert rows["adaptive_astar"]["mean_excess_cells"] >= -1e-9
    assert "jps / tcod" in out and "Each target: met, or the measured gap" in out
    assert len(data["targets"]) == 7
    for t in data["targets"]:
        assert t["measured"] > 0 and (t["gap"] is None) == t["met"], t
    speed = data["speed"]
    assert all(r["jps_plus"]["optimal_lengths"] == r["jps_plus"]["queries"]
               for r in (m["rows"] for m in data["maps"].values()))
    assert speed["jps_plus_index"]["den520d"]["bytes_per_cell"] >= 16
    for r in speed["adaptive_queue"]["rows"]:       # both heaps searched every query
        assert r["binary_expanded"] > 0 and r["quaternary_expanded"] > 0, r
    for m in data["memory"]:
        assert m["size"] == 1024 and m["peak_bytes"] > 0 and m["length"] > 0


def test_bench_service_small(tmp_path):
    bench(tmp_path, "service", "--queries", "40")
    data = json.loads((tmp_path / "service.json").read_text())
    scenarios = {(r["scenario"], r["server"], r["clients"]) for r in data["runs"]}
    assert len(scenarios) == (3 + 2 + 2) * 2          # the 64x64 scenario has the bare peer
    assert {r["vs_bare"] is not None for r in data["ratios"]} == {True, False}
    for r in data["runs"]:
        assert r["requests"] > 0 and r["errors"] == 0, r
        assert r["p99_ms"] >= r["p50_ms"] > 0
    assert data["peak_rss_mb"]["ours"] > 0


def test_bench_fleet_small(tmp_path, movingai_dir):
    out = bench(tmp_path, "fleet", "--movingai", str(movingai_dir))
    data = json.loads((tmp_path / "fleet.json").read_text())
    assert data["invalid"] == []
    for row in data["scenario"] + data["warehouse"]:
        for key in ("lacam_first", "lacam_1s"):
            r = row[key]
            assert r["solved"] and r["valid"] and r["checker_agrees"], (row["robots"], key, r)
            assert r["quality"] >= 1.0
        assert row["lacam_1s"]["refine_iterations"] > 0
    for row in data["small"]:
        assert row["cbs"]["optimal"]
        for other in ("lacam", "pibt", "prioritized"):
            if row[other]["solved"]:
                assert row[other]["soc"] >= row["cbs"]["soc"]
    assert data["memory"][0]["peak_delta_kb"] >= 0
    assert "random-32-32-10" in out and "LaCAM3" in out


def test_bench_maps_small(tmp_path):
    out = bench(tmp_path, "maps")
    data = json.loads((tmp_path / "maps.json").read_text())
    [edit] = data["edits"]
    assert edit["edit_ms"] > 0 and edit["rebuild_ms"] > 0
    rep = data["replicas"]
    assert rep is not None and rep["rounds"] == 4 and rep["visible_ms_max"] < 1000
    assert "replica B" in out


def _numbers(text: str) -> set[float]:
    return {float(n) for n in re.findall(r"\d+(?:\.\d+)?", text)}


def _paper_figures(path) -> set[float]:
    """Every number ../shared/paper-figures.md states in its abstract and table sections,
    less map sizes (30 × 30), section and reference numbers ((4.3), [29]), "≥ 45°", "1-based"
    and the "1 −" of its arithmetic note."""
    keep, out = False, set()
    for line in path.read_text().splitlines():
        if line.startswith("## "):
            keep = line.startswith(("## Abstract", "## Table 1", "## Table 2", "## Table 5"))
            continue
        if keep:
            line = re.sub(r"\d+ × \d+|\(4\.\d\)|\[\d+\]|≥ 45°|1-based|\b1 − ", " ", line)
            out |= _numbers(line)
    return out


def test_bench_paper_sets_every_figure_beside_ours(tmp_path, movingai_dir):
    bench(tmp_path, "paper")
    md = (tmp_path / "paper.md").read_text()
    beside = md[md.index("### The paper's figures beside ours"):]
    beside = beside[:beside.index("\n### ")]
    table5 = [ln for ln in md.splitlines() if ln.startswith(("| swapped:", "| random:"))]
    shown: set[float] = set()
    for line in beside.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("| figure"):
            paper, ours = cells.index("paper"), cells.index("ours")
        elif line.startswith("| ") and len(cells) > ours:
            assert cells[ours] and cells[ours] != "not measured", line
            shown |= _numbers(cells[paper])
    for line in table5:        # the paper's pairs, each beside our measurements
        assert line.count(" ms, ") == 4, line
        shown |= _numbers(line.split("|")[1].split(", ours")[0])
    missing = _paper_figures(movingai_dir.parent / "paper-figures.md") - shown
    assert not missing, sorted(missing)
    data = json.loads((tmp_path / "results.json").read_text())
    counts = data["paper_figure_counts"]
    assert f"{counts['direction']} of {counts['judged']} of the paper's figures reproduced " \
           f"in direction, {counts['size']} of {counts['with_size']} in size" in md
    assert {r["status"] for r in data["phantom_rows"]} == {"not reproducible (reference not given)"}
    assert all(r["direction"] is not None for r in data["paper_figures"])
