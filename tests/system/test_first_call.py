"""The first plans of a fresh process keep small budgets: loading (or compiling) the
kernels comes before the budget starts, so a 200 ms plan and a 200 ms fleet succeed
however long that took."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

SCRIPT = """
import time
import numpy as np
from planner_core import Grid, plan
from planner_core.fleet import plan_fleet
blocked = np.zeros((30, 30), bool)
blocked[5:25, 15] = True
grid = Grid(blocked)
t0 = time.perf_counter()
r = plan(grid, (0, 0), (29, 29), "theta_star", timeout_ms=200)
fp = plan_fleet(grid, [("a", (0, 0), (29, 29)), ("b", (29, 29), (0, 0))], "lacam",
                time_limit_ms=200)
print(round(r.metrics.length, 3), fp.metrics.sum_of_costs, round(time.perf_counter() - t0, 1))
"""


def test_a_fresh_process_plans_within_200_ms_budgets():
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    length, soc, _ = r.stdout.split()
    assert float(length) > 29 * 2 ** 0.5 - 1e-6 and int(soc) >= 2 * 58
