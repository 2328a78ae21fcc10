"""The bundled maps' generator and `planner bench paper`."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from planner_bench import paper
from planner_core import plan

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


def test_generator_is_deterministic_and_matches_committed_maps(tmp_path):
    for out in (tmp_path / "a", tmp_path / "b"):
        subprocess.run([sys.executable, str(ROOT / "maps" / "generate.py"), "--out", str(out)],
                       check=True, capture_output=True)
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert len(files) == 8
    for name in files:
        a = (tmp_path / "a" / name).read_bytes()
        assert a == (tmp_path / "b" / name).read_bytes(), name
        assert a == (ROOT / "maps" / name).read_bytes(), f"maps/{name} differs from the generator"


def test_bundled_maps_have_the_papers_kinds_and_endpoints():
    maps = paper.bundled_maps()
    want = {"paper-outdoor-30": ((30, 30), (1, 1), (27, 27)),
            "paper-maze-60": ((60, 60), (1, 1), (57, 57)),
            "paper-solar-100": ((100, 100), (1, 1), (98, 98)),
            "warehouse-300x200": ((300, 200), (3, 3), (296, 196))}
    for mid, (size, start, goal) in want.items():
        pm = maps[mid]
        assert (pm.grid.width, pm.grid.height) == size and pm.start == start and pm.goal == goal
        assert pm.grid.resolution == 1.0
        assert plan(pm.grid, start, goal, "astar").metrics.length > 0


def test_ablation_rows_differ_exactly_in_the_option_they_name():
    base = paper.ABLATION[0]
    assert base.algorithm == "astar" and base.options == {"heuristic": "euclidean"}
    named = {"+ adaptive estimation function": {"weight": "adaptive"},
             "+ distance model": {"heuristic": "mean_euclid_manhattan"},
             "+ redundant point deletion": {"smoothing": "redundant_point_deletion"}}
    for row in paper.ABLATION[1:4]:
        changed = {k: v for k, v in row.options.items() if base.options.get(k) != v}
        assert row.algorithm == "astar" and changed == named[row.label], row
    # and "all three" is the catalogue's adaptive A*, whose preset is exactly the three
    from planner_core.algorithms import ALGORITHMS
    o = ALGORITHMS[paper.ABLATION[4].algorithm].base_options()
    assert (o.weight, o.heuristic, o.smoothing) == ("adaptive", "mean_euclid_manhattan",
                                                    "redundant_point_deletion")


@pytest.fixture(scope="module")
def bench_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    r = subprocess.run([sys.executable, "-m", "planner_cli", "bench", "paper", "--quick",
                        "--queries", "5", "--out", str(out)], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return out, r.stdout


def test_bench_paper_json_has_every_table(bench_out):
    out, stdout = bench_out
    data = json.loads((out / "results.json").read_text())
    rows = data["rows"]
    tables = {r["table"] for r in rows}
    assert tables == {"table1", "table2", "table3", "table4", "table5", "table5_seeded",
                      "random_pairs"}
    for r in rows:
        assert {"table", "map", "start", "goal", "algorithm", "label", "status"} <= set(r)
        if r["status"] == "ok":
            assert {"time_ms", "length", "grid_path_length", "expanded_nodes",
                    "turns_ge_45"} <= set(r)
    t1 = {r["label"] for r in rows if r["table"] == "table1"}
    assert t1 == {r.label for r in paper.ABLATION}
    t2 = {r["label"] for r in rows if r["table"] == "table2"}
    assert {"Dijkstra", "JPS", "Theta*", "A* (Euclidean) + redundant point deletion"} <= t2
    # the phantom rows are never filled with another algorithm's numbers
    assert not any("Chen" in r["label"] or "Zhang" in r["label"] for r in rows)
    # two rows in each of Tables 2-4, and both again under the figures beside ours
    assert stdout.count("not reproducible (reference not given)") == 8
    for name in ("paper-outdoor-30-paths.png", "paper-maze-60-metrics.png"):
        assert (out / "figures" / name).stat().st_size > 1000
    # random pairs: 5 per bundled map, every row planned
    rp = [r for r in rows if r["table"] == "random_pairs" and r["map"] == "paper-maze-60"]
    assert len(rp) == 5 * len(paper.COMPARISON)


def test_bench_paper_numbers_agree_with_plan(bench_out):
    """A row's lengths and expansions are those plan() gives for the same query."""
    out, _ = bench_out
    rows = json.loads((out / "results.json").read_text())["rows"]
    maps = paper.bundled_maps()
    for r in [r for r in rows if r["table"] == "table3"]:
        pm = maps[r["map"]]
        res = plan(pm.grid, tuple(r["start"]), tuple(r["goal"]), r["algorithm"], **r["options"])
        assert res.metrics.length == pytest.approx(r["length"])
        assert res.metrics.expanded_nodes == r["expanded_nodes"]
