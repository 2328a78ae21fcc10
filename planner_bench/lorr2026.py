"""``planner bench lorr2026``: the League of Robot Runners 2026 start-kit's default entry and
ours on the same instances, one after the other, in the official simulator.

The kit (``../shared/lorr/build-2026.sh MIRROR KIT``) is the referee: it runs the ticks,
draws the delays, judges collisions and task rules, and writes the counts. Ours runs as
Python entries (``planner lorr entry``); the default as the kit's C++ (traffic-flow guided
PIBT, a greedy scheduler, the dependency executor). Per instance and entry the table has
tasks finished, the kit's planner and schedule errors and entry timeouts, the plans the
kit found late (its log's "planner timeout"), our plan times, and the wall time.

``--variant SEED`` writes, beside each instance, one with other robots (as many, at
other free cells), other tasks (2 or 3 errands each) and delays twice as frequent and up
to twice as long, and runs that too.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import numpy as np

from planner_core.lorr_kit import PLAN_TIMES_ENV, write_entry

#: the kit's counts, by our names
COUNTS = {"tasks": "numTaskFinished", "planner_errors": "numPlannerErrors",
          "schedule_errors": "numScheduleErrors", "entry_timeouts": "numEntryTimeouts"}


def _binary(kit: Path) -> Path:
    b = kit / "build" / "lifelong"
    if not b.is_file():
        raise SystemExit(f"no kit binary at {b}: build it with ../shared/lorr/build-2026.sh")
    return b


def run_entry(binary: Path, instance: Path, ticks: int, out: Path, ours: bool) -> dict:
    """One run of the kit on ``instance``; its counts, late plans and wall time."""
    name = "ours" if ours else "default"
    work = out / name
    work.mkdir(parents=True, exist_ok=True)
    result = work / f"{instance.stem}.json"
    cmd = [str(binary), "-i", str(instance.resolve()), "-s", str(ticks), "-o",
           str(result.resolve()), "-c", "3"]
    env = dict(os.environ)
    times = work / f"{instance.stem}.plan_ms"
    if ours:
        write_entry(work)
        cmd += ["--plannerPython", "true", "--schedulerPython", "true",
                "--executorPython", "true"]
        env["PYTHONPATH"] = sysconfig.get_paths()["purelib"]
        env[PLAN_TIMES_ENV] = str(times.resolve())
        times.unlink(missing_ok=True)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    (work / f"{instance.stem}.log").write_text(proc.stdout + proc.stderr)
    row = {"entry": name, "instance": instance.stem, "ticks": ticks, "wall_s": round(wall, 1),
           "exit": proc.returncode,
           "late_plans": proc.stdout.count("planner timeout")}
    if proc.returncode == 0 and result.is_file():
        summary = json.loads(result.read_text())
        row.update({k: summary.get(v) for k, v in COUNTS.items()})
    if ours and times.is_file():
        ms = np.loadtxt(times, ndmin=1)
        if len(ms):
            row.update(plan_ms_p50=round(float(np.median(ms)), 1),
                       plan_ms_max=round(float(ms.max()), 1), plans=int(len(ms)))
    return row


def _connected(map_path: Path) -> np.ndarray:
    """The free cells (bool ``[row, col]``) of the map's largest 4-connected part."""
    from scipy import ndimage

    from .lorr import read_map
    labels, count = ndimage.label(~read_map(map_path))
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def write_variant(instance: Path, seed: int, out: Path) -> Path:
    """An instance on the same map with other robots (at other cells), other tasks (each
    of the instance's tasks at random, every errand moved to a cell at most 4 away) and
    delays twice as frequent and up to twice as long."""
    spec = json.loads(instance.read_text())
    base = instance.parent
    free = _connected(base / spec["mapFile"])
    rows, cols = free.shape
    cells = np.flatnonzero(free.ravel())
    rng = np.random.default_rng(seed)
    n = int(spec["teamSize"])
    folder = out / "variants"
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{instance.stem}-v{seed}"
    agents = folder / f"{stem}.agents"
    agents.write_text(f"# a variant of {instance.name}, seed {seed}\n{n}\n" + "\n".join(
        map(str, rng.choice(cells, n, replace=False))) + "\n")
    lines = [ln for ln in (base / spec["taskFile"]).read_text().splitlines()
             if ln.strip() and not ln.startswith("#")][1:]          # after the count
    original = [[int(x) for x in ln.split(",")] for ln in lines]

    def near(loc: int) -> int:
        y, x = divmod(loc, cols)
        y0, x0 = max(0, y - 4), max(0, x - 4)
        ys, xs = np.nonzero(free[y0:y + 5, x0:x + 5])
        if len(ys) == 0:
            return int(rng.choice(cells))
        k = rng.integers(len(ys))
        return int((y0 + ys[k]) * cols + x0 + xs[k])

    tasks = folder / f"{stem}.tasks"
    lines = [",".join(str(near(loc)) for loc in original[rng.integers(len(original))])
             for _ in range(len(original))]
    tasks.write_text(f"# a variant of {instance.name}, seed {seed}\n{len(lines)}\n"
                     + "\n".join(lines) + "\n")
    delay = dict(spec["delayConfig"])
    delay.update(seed=seed, pDelay=min(1.0, 2 * float(delay["pDelay"])),
                 maxDelay=2 * int(delay["maxDelay"]))
    map_link = folder / Path(spec["mapFile"]).name       # the kit reads files beside it
    if not map_link.exists():
        map_link.symlink_to((base / spec["mapFile"]).resolve())
    spec.update(mapFile=map_link.name, agentFile=agents.name, taskFile=tasks.name,
                delayConfig=delay)
    path = folder / f"{stem}.json"
    path.write_text(json.dumps(spec, indent=2))
    return path


def executor_ms(robots: int = 10_000, side: int = 300, seed: int = 0) -> dict:
    """The dependency executor's cost for ``robots`` on a ``side`` × ``side`` map with 10%
    obstacles: median ms of staging a 4-action window (legal joint actions) and of a tick
    with a tenth of the robots finishing an action."""
    from planner_core import Grid
    from planner_core.fleet.execution import DependencyExecutor
    from planner_core.fleet.graph import fleet_grid
    from planner_core.fleet.models import ROTATION, apply, legalise
    rng = np.random.default_rng(seed)
    fg = fleet_grid(Grid(rng.random((side, side)) < 0.1))
    pos = rng.choice(fg.size, robots, replace=False)
    head = rng.integers(0, 4, robots)
    ex = DependencyExecutor(fg.nbrs, pos, head, window=4)
    adopt, tick = [], []
    for _ in range(20):
        p, h = ex.predicted
        plan = []
        for _ in range(4):
            a = rng.choice(4, robots, p=[0.7, 0.1, 0.1, 0.1]).astype(np.int64)
            legalise(ROTATION, fg.nbrs, p, h, a, False)
            plan.append(a)
            p, h = apply(ROTATION, fg.nbrs, p, h, a)
        t0 = time.perf_counter()
        ex.adopt(np.array(plan))
        adopt.append(time.perf_counter() - t0)
        go = ex.tick()
        for _ in range(10):
            done = (go & (rng.random(robots) < 0.1)).astype(np.int64)
            t0 = time.perf_counter()
            go = ex.tick(done)
            tick.append(time.perf_counter() - t0)
    return {"robots": robots, "adopt_ms_p50": round(1000 * float(np.median(adopt)), 2),
            "tick_ms_p50": round(1000 * float(np.median(tick)), 3)}


def _table(rows: list[dict]) -> str:
    head = ("| instance | entry | tasks | ratio | planner errors | schedule errors | "
            "entry timeouts | late plans | plan ms p50 / max | wall s |\n"
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n")
    base = {r["instance"]: r.get("tasks") for r in rows if r["entry"] == "default"}
    out = []
    for r in rows:
        ref = base.get(r["instance"])
        ratio = f"{r['tasks'] / ref:.2f}" if r.get("tasks") is not None and ref else "-"
        plan = f"{r['plan_ms_p50']} / {r['plan_ms_max']}" if "plan_ms_p50" in r else "-"
        out.append(f"| {r['instance']} | {r['entry']} | {r.get('tasks', 'exit ' + str(r['exit']))}"
                   f" | {ratio} | {r.get('planner_errors', '-')} | "
                   f"{r.get('schedule_errors', '-')} | {r.get('entry_timeouts', '-')} | "
                   f"{r['late_plans']} | {plan} | {r['wall_s']} |")
    return head + "\n".join(out) + "\n"


def run(instances: list[str], kit: str, ticks: int, out: Path,
        variant: int | None = None) -> int:
    """Run the kit's default entry and ours on every instance (and its variant); write
    ``out/results.json`` and ``out/table.md``. Exit 1 when a run failed or erred."""
    binary = _binary(Path(kit))
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in instances:
        p = Path(name)
        paths += sorted(p.rglob("*.json")) if p.is_dir() else [p]
    if variant is not None:
        paths += [write_variant(p, variant, out) for p in list(paths)]
    rows = []
    for p in paths:
        for ours in (False, True):
            row = run_entry(binary, p, ticks, out, ours)
            rows.append(row)
            print(json.dumps(row), flush=True)
            (out / "results.json").write_text(json.dumps(rows, indent=1))
            (out / "table.md").write_text(_table(rows))
    bad = [r for r in rows if r["exit"] != 0 or r.get("planner_errors")
           or r.get("schedule_errors")]
    cost = executor_ms()
    (out / "executor.json").write_text(json.dumps(cost))
    print(_table(rows))
    print(f"dependency executor, {cost['robots']} robots: staging a window "
          f"{cost['adopt_ms_p50']} ms, a tick {cost['tick_ms_p50']} ms (medians)")
    if bad:
        print(f"{len(bad)} runs failed or erred", file=sys.stderr)
    return 1 if bad else 0
