"""``planner bench delays`` on an instance written here: its four sessions run, its own
checker finds no overlap, and its table and figures are written."""
import json

import numpy as np

from planner_bench.delays import MODES, run
from tests.planner_bench.test_lorr import write_instance


def test_the_delay_bench_runs_its_four_sessions(tmp_path):
    rng = np.random.default_rng(5)
    rows = ["".join("@" if rng.random() < 0.1 else "." for _ in range(10)) for _ in range(8)]
    free = [r * 10 + c for r in range(8) for c in range(10) if rows[r][c] == "."]
    inst = write_instance(tmp_path, rows, [int(v) for v in rng.choice(free, 8, replace=False)],
                          [int(v) for v in rng.choice(free, 100)])
    code = run(str(inst), 60, tmp_path / "out", rollouts=2, window=2,
               step_every=2)
    assert code == 0
    result = json.loads((tmp_path / "out" / "delays.json").read_text())
    rows_out = {r["mode"]: r for r in result["rows"]}
    assert set(rows_out) == set(MODES)
    assert all(r["overlaps"] == 0 and r["blocked_moves"] == 0 for r in rows_out.values())
    assert rows_out["follow"]["held_share"] > 0 and rows_out["follow_no_delays"]["held_share"] == 0
    assert rows_out["follow_no_delays"]["errands"] > 0
    assert "follow_vs_lockstep" in result["ratios"]
    assert "| follow |" in (tmp_path / "out" / "delays.md").read_text()
