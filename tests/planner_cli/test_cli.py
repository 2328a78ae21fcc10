"""The `planner` command line."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from planner_core.formats import load_map_file
from tests.helpers.oracle import distances

ROOT = Path(__file__).resolve().parents[2]
MAP = ROOT / "maps" / "paper-maze-60.png"


def planner(*args):
    return subprocess.run([sys.executable, "-m", "planner_cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_plan_json_and_overlay(tmp_path):
    out = tmp_path / "o.png"
    r = planner("plan", str(MAP), "--start", "1,1", "--goal", "57,57", "--algorithm", "jps",
                "--json", "--overlay", str(out))
    assert r.returncode == 0, r.stderr
    body = json.loads(r.stdout)
    want = distances(load_map_file(MAP).blocked, (1, 1))[57, 57]
    assert body["status"] == "ok" and body["optimal"] is True
    assert body["metrics"]["length"] == pytest.approx(want)
    assert Image.open(out).format == "PNG"


def test_plan_text_and_options(movingai_dir):
    r = planner("plan", str(movingai_dir / "random-32-32-10.map"), "--start", "0,0",
                "--goal", "31,31", "--algorithm", "astar", "--options", '{"connectivity": 4}')
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("astar: length ")


def test_errors_exit_2_with_the_error_code(tmp_path):
    r = planner("plan", str(MAP), "--start", "1,1", "--goal", "2,4", "--json")
    assert r.returncode == 2
    assert json.loads(r.stderr)["error"]["code"] == "GOAL_OCCUPIED"
    r = planner("plan", str(tmp_path / "missing.map"), "--start", "0,0", "--goal", "1,1")
    assert r.returncode == 2 and "INVALID_MAP" in r.stderr
    r = planner("plan", str(MAP), "--start", "one", "--goal", "1,1")
    assert r.returncode == 2 and "expected X,Y" in r.stderr
    r = planner("plan", str(MAP), "--start", "1,1", "--goal", "5,5", "--options", "[1]")
    assert r.returncode == 2 and "options must be a JSON object" in r.stderr


def test_help_says_what_each_option_does_and_an_unknown_planner_lists_the_choices():
    from planner_core import ALGORITHMS
    top = planner("--help")
    assert top.returncode == 0 and "``" not in top.stdout
    import argparse
    from planner_cli import build_parser
    commands = next(a for a in build_parser()._actions
                    if isinstance(a, argparse._SubParsersAction)).choices
    assert set(commands) == {"plan", "bench", "warm", "serve", "lorr"}
    for name, sub in commands.items():
        assert planner(name, "--help").returncode == 0
        for action in sub._actions:
            assert action.help, (name, action.dest)          # each says what it is for
    def said(command):
        return " ".join(planner(command, "--help").stdout.split())
    assert "(default: adaptive_astar)" in said("plan") and "(default: None)" not in said("plan")
    assert "(default: 1000.0)" in said("bench")
    r = planner("plan", str(MAP), "--start", "1,1", "--goal", "57,57", "--algorithm", "nope")
    assert r.returncode == 2 and "INVALID_PLANNER" in r.stderr
    assert all(name in r.stderr for name in ALGORITHMS), r.stderr


def test_bench_peers_without_movingai_maps(tmp_path):
    r = planner("bench", "peers", "--quick", "--movingai", str(tmp_path / "none"),
                "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "MovingAI maps" in r.stderr


def test_lorr_entry_writes_the_kits_three_files(tmp_path):
    r = planner("lorr", "entry", str(tmp_path))
    assert r.returncode == 0, r.stderr
    for sub, module in (("user_planner", "pyMAPFPlanner"), ("user_scheduler", "pyTaskScheduler"),
                        ("user_executor", "pyExecutor")):
        text = (tmp_path / "python" / sub / f"{module}.py").read_text()
        assert f"as {module}" in text and "planner_core.lorr_kit" in text


def test_bench_lorr2026_needs_the_kit(tmp_path):
    r = planner("bench", "lorr2026", str(tmp_path / "x.json"), "--out", str(tmp_path))
    assert r.returncode == 2 and "--kit" in r.stderr
    r = planner("bench", "lorr2026", str(tmp_path / "x.json"), "--kit", str(tmp_path),
                "--out", str(tmp_path))
    assert r.returncode != 0 and "build-2026.sh" in r.stderr
