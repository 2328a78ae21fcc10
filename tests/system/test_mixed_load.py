"""A mixed load on a real server (planner bench load, short): valid requests fail only with
documented 503s (or a TIMEOUT, their budget spent on a busy machine), hostile ones never
get a 5xx, and /healthz always answers. How fast it answers is the machine's (the bench
reports it); that no loop callback computes for long is test_event_loop's."""
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def test_valid_requests_survive_hostile_clients(tmp_path):
    r = subprocess.run([sys.executable, "-m", "planner_cli", "bench", "load", "--quick",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    result = json.loads((tmp_path / "load.json").read_text())
    print(r.stdout[-600:])
    assert result["valid"] > 500 and result["hostile"] > 50
    assert result["valid_failures"] == 0, result["failures_sample"]
    assert result["hostile_5xx"] == 0
    assert result["healthz_failures"] == 0 and result["healthy_after"]
    assert r.returncode == 0
