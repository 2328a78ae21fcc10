"""The layers hold: the library's single-robot planner plans with only numpy, numba,
Pillow and PyYAML (scipy and orjson are the fleet layer's: pyproject.toml) in a fresh virtual
environment without the web stack; `planner plan` works
there, and `planner serve` says what to install. And nothing in planner_core imports the
service, the benchmarks or the CLI."""
import ast
import os
import subprocess
import venv
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
CORE = ["numpy", "numba", "pillow", "pyyaml"]

SCRIPT = """
import importlib.util, sys
import numpy as np
from planner_core import Grid, plan, cost_matrix
for web in ("fastapi", "uvicorn", "pydantic", "starlette", "scipy", "orjson"):
    assert importlib.util.find_spec(web) is None, web
blocked = np.zeros((20, 30), bool); blocked[5:15, 10] = True
r = plan(Grid(blocked), (0, 0), (29, 19), "astar")
m = cost_matrix(Grid(blocked), [(0, 0)], [(29, 19)])
assert abs(m.costs[0][0] - r.metrics.grid_path_length) < 1e-9
print("planned", round(r.metrics.length, 3))
"""


@pytest.fixture(scope="module")
def bare_env(tmp_path_factory):
    d = tmp_path_factory.mktemp("venv")
    venv.create(d, with_pip=True)
    py = d / "bin" / "python"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", *CORE], capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return py, d


def test_library_plans_without_the_web_stack(bare_env):
    py, d = bare_env
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(d / "numba")}
    r = subprocess.run([str(py), "-c", SCRIPT], capture_output=True, text=True, env=env,
                       timeout=900, cwd=d)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.startswith("planned")
    # the CLI plans too, and `serve` names the extra to install
    cli = [str(py), "-m", "planner_cli"]
    p = subprocess.run(cli + ["plan", str(ROOT / "maps" / "paper-maze-60.png"), "--start", "1,1",
                              "--goal", "57,57", "--algorithm", "astar", "--json"],
                       capture_output=True, text=True, env=env, timeout=900, cwd=d)
    assert p.returncode == 0 and '"status": "ok"' in p.stdout, p.stderr[-2000:]
    s = subprocess.run(cli + ["serve"], capture_output=True, text=True, env=env, timeout=120,
                       cwd=d)
    assert s.returncode == 2 and "pip install -e '.[service]'" in s.stderr, s.stderr


def test_planner_core_imports_nothing_of_the_service():
    for path in (ROOT / "planner_core").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                top = n.split(".")[0]
                assert top not in ("app", "planner_bench", "planner_cli", "fastapi", "uvicorn",
                                   "pydantic", "starlette", "httpx"), (path, n)
