"""``planner bench lifelong INSTANCE.json``: the lifelong planner
(:class:`planner_core.fleet.lifelong.LifelongPlanner`, rotation model) on a League of Robot
Runners instance, simulated under the 2023 rules (:mod:`.lorr`), one planner call per time
step within ``--step-ms`` of wall time (a late call makes every robot wait that step).

Writes ``OUT/<instance>.json`` (the start-kit's output format), ``OUT/<instance>.png``
(errands finished per step) and ``OUT/summary.json`` (errands, validity, step times, the
referee's figures); with ``--referee PATH`` (a start-kit built by
``../shared/lorr/build-referee.sh``) the run is replayed by the official code in evaluation
mode and its ``AllValid`` and ``numTaskFinished`` are reported beside ours.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from planner_core import Grid
from planner_core.fleet.errands import assign_nearest
from planner_core.fleet.goal_tables import DEFAULT_BYTES
from planner_core.fleet.lifelong import TIMED_OUT, LifelongPlanner, operation_depth
from .lorr import InstanceError, Instance, Simulation, load_instance, per_250
from .report import machine

#: the planner's share of the step (the rest: the simulator and Python around the call)
PLANNER_SHARE = 0.8
#: steps a rollout looks ahead (:class:`LifelongPlanner`; longer ones did no better:
#: docs/BENCHMARKS.md)
HORIZON = 5
#: actions per operation: the planner's rule (6, or 3 on dense fleets, where 6 did worse:
#: :func:`planner_core.fleet.lifelong.operation_depth`, docs/BENCHMARKS.md)
DEPTH = "auto"
#: the operations planner's LNS over paths: actions ahead, where the fleet is sparse
#: (0: none; 15, 20 and 25 finished alike on MR23-I-04: docs/BENCHMARKS.md)
PATH_HORIZON = 20


def simulation_time(path: Path) -> int | None:
    """The archive's simulation time of an instance (``simulation_time.json`` beside it or
    one level up), or None."""
    for d in (path.parent, path.parent.parent):
        f = d / "simulation_time.json"
        if f.is_file():
            try:
                table = json.loads(f.read_text())
            except ValueError:
                return None
            for key in (path.stem, path.name, path.stem.split("-", 1)[-1]):
                if key in table:
                    return int(table[key])
    return None


def _cells(inst: Instance, locs: np.ndarray) -> np.ndarray:
    out = np.stack([locs % inst.cols, locs // inst.cols], 1)
    out[locs < 0] = -1
    return out


def simulate(inst: Instance, steps: int, step_ms: float, seed: int = 0,
             progress: bool = False, horizon: int = HORIZON,
             assigner: str = "instance", window: int = 1,
             replan: bool = False, rollouts: int = 0,
             planner_kind: str = "operations", guidance: str = "auto",
             depth: int | str = DEPTH,
             lns: bool = True, throttle: float = 0.0,
             path_horizon: int = PATH_HORIZON,
             table_bytes: int = DEFAULT_BYTES) -> tuple[Simulation, dict]:
    """Run ``steps`` steps; returns the simulation and the step figures. ``assigner``:
    ``instance`` (the instance's 2023 strategy) or ``nearest`` (ours,
    :func:`planner_core.fleet.errands.assign_nearest`, on the planner's tables).
    ``window`` > 1: the planner commits to that many joint actions, robots never follow
    one another (so that a robot may run late: what a dispatcher's session needs);
    ``replan``: every step plans afresh, the window not followed, its random draws from
    the step's number (a session's rules); ``rollouts`` > 0: exactly that many a step.
    ``planner_kind``: ``operations`` (EPIBT and LNS with ``guidance``, ``depth`` actions
    per operation, ``lns``, ``throttle``, ``path_horizon``: LNS over paths across that
    many actions, 0 none) or ``cells`` (PIBT over the cells, rollouts); ``table_bytes``:
    the bound of its distance tables."""
    ops = planner_kind == "operations"
    planner = LifelongPlanner(Grid(inst.blocked), len(inst.starts), "rotation", seed=seed,
                              horizon=path_horizon if ops else max(horizon, window), window=window,
                              follow=window == 1, replan=replan, rollouts=rollouts,
                              operations=ops, guidance=guidance, depth=depth, lns=lns,
                              throttle=throttle, table_bytes=table_bytes)
    vertex = planner.fg.vertex

    made = []                 # the simulation (it gives its first errands as it is made)

    def nearest(robots, robot_locs, pool_locs, ages):
        goals = made[0].goals() if made else np.empty(0, np.int64)
        return assign_nearest(planner.tables, vertex[robot_locs], vertex[pool_locs],
                              waited=ages, busy=vertex[goals[goals >= 0]])
    sim = Simulation(inst, assigner=nearest if assigner == "nearest" else None)
    made.append(sim)
    times, tried, timed_out, cancelled = [], [], 0, 0
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="step", file=sys.stderr)
    for t in range(steps):
        t0 = time.perf_counter()
        actions, rep = planner.step(_cells(inst, sim.loc), sim.head,
                                    _cells(inst, sim.goals()), step_ms * PLANNER_SHARE,
                                    seed=t if replan else None)
        ms = (time.perf_counter() - t0) * 1000.0
        times.append(ms)
        tried.append(rep.rollouts)
        sim.planner_times.append(ms / 1000.0)
        timed_out += rep.status == TIMED_OUT
        cancelled += rep.cancelled
        sim.step(None if ms > step_ms else actions)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(errands=sim.finished, per_step=f"{sim.finished / (t + 1):.2f}",
                            ms=f"{ms:.0f}")
    if bar is not None:
        bar.close()
    a = np.array(times)
    stats = {"steps": steps, "step_ms_budget": step_ms,
             "step_ms_median": float(np.median(a)), "step_ms_p99": float(np.percentile(a, 99)),
             "step_ms_max": float(a.max()), "planner_timed_out_steps": int(timed_out),
             "planner": planner_kind, "guidance": planner.guidance if ops else None,
             "depth": planner.depth if ops else None, "lns": lns if ops else None,
             "throttle": throttle if ops else None,
             "path_horizon": planner.ops.horizon if ops else None,
             "rollouts_per_step_median": float(np.median(tried)),
             "moves_cancelled_by_final_check": int(cancelled),
             "distance_tables_built": planner.tables.built,
             "distance_table_bytes": planner.tables.bytes,
             "distance_table_bound_bytes": table_bytes,
             "state_bytes_per_robot": (planner.tables.bytes + 8 * 4 * len(inst.starts))
             / len(inst.starts)}
    return sim, stats


def _run_service(inst: Instance, steps: int, step_ms: float, urls: list[str] | None,
                 out: Path, window: int, before_step=None, suffix: str = "",
                 vda: bool = False, rollouts: int = 0) -> int:
    """Through a fleet session: over HTTP on ``urls``, or in this process (None)."""
    from .lifelong_service import drive
    where = "in process" if urls is None else f"over HTTP ({', '.join(urls)})"
    print(f"{inst.name}: {len(inst.starts)} robots through a session {where}, {steps} "
          f"steps, {step_ms:g} ms per step, window {window}", file=sys.stderr)
    sim, stats = drive(inst, steps, step_ms, urls, window, progress=True,
                       before_step=before_step, vda=vda, rollouts=rollouts)
    name = f"{inst.name}-{'session' if urls is None else 'service'}{suffix}" + \
        ("-vda5050" if vda else "") + \
        (f"-rollouts{rollouts}" if rollouts else "")
    summary = {"instance": inst.name, "assigner": "session", "robots": len(inst.starts),
               "all_valid": sim.all_valid, "invalid_steps": sim.invalid_steps, **stats,
               "machine": machine()}
    _record(out, name, summary)
    return 0 if sim.all_valid else 1


def _record(out: Path, name: str, summary: dict) -> None:
    """``summary`` under ``name`` in ``OUT/summary.json`` (kept beside earlier runs)."""
    out.mkdir(parents=True, exist_ok=True)
    summaries = out / "summary.json"
    table = json.loads(summaries.read_text()) if summaries.is_file() else {}
    table[name] = summary
    summaries.write_text(json.dumps(table, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if k != "machine"}, indent=1))


def plot(sim: Simulation, path: Path, title: str) -> None:
    """Errands finished per step (a 20-step moving mean) and in total, as a PNG."""
    w, h, pad = 900, 360, 40
    per = np.array(sim.finished_per_step, float)
    if len(per) == 0:
        return
    k = min(20, len(per))
    mean = np.convolve(per, np.ones(k) / k, mode="valid")
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    d.rectangle([pad, pad, w - pad, h - pad], outline=(120, 120, 120))
    top = max(mean.max(), 1e-9)
    pts = [(pad + (w - 2 * pad) * i / max(len(mean) - 1, 1),
            h - pad - (h - 2 * pad) * v / top) for i, v in enumerate(mean)]
    d.line(pts, fill=(30, 90, 200), width=2)
    d.text((pad, 10), f"{title}: {sim.finished} errands in {len(per)} steps; errands per "
                      f"step (mean of {k}), max {top:.1f}", fill=(0, 0, 0))
    img.save(path)


def referee(binary: str, instance: Path, plan: Path, steps: int) -> dict:
    """The start-kit's evaluation of ``plan`` (its ``Planner Paths``)."""
    proc = subprocess.run([binary, "--inputFile", str(instance), "-o", str(plan),
                           "--evaluationMode", "true", "--simulationTime", str(steps)],
                          capture_output=True, text=True, timeout=3600)
    out = Path(str(plan) + ".eval.json")
    if proc.returncode != 0 or not out.is_file():
        return {"error": f"referee exited {proc.returncode}: {proc.stderr[-500:]}"}
    js = json.loads(out.read_text())
    return {"AllValid": js.get("AllValid"), "numTaskFinished": js.get("numTaskFinished")}


def run_instance(instance: str, steps: int | None, step_ms: float, referee_bin: str | None,
                 out: Path, assigner: str = "instance", window: int = 1,
                 service: str | None = None, replicas: int = 0, kill_every: int = 0,
                 replan: bool = False, vda: bool = False, rollouts: int = 0,
                 session: bool = False, planner_kind: str = "operations",
                 guidance: str = "auto", depth: int | str = DEPTH, lns: bool = True,
                 throttle: float = 0.0, path_horizon: int = PATH_HORIZON,
                 table_bytes: int = DEFAULT_BYTES) -> int:
    """Run one instance (see the module); returns the exit code (0: every run valid and,
    with the referee, confirmed)."""
    path = Path(instance)
    try:
        inst = load_instance(path)
    except InstanceError as e:
        print(f"planner bench lifelong: {e}", file=sys.stderr)
        return 2
    deep = operation_depth(depth, len(inst.starts), int((~inst.blocked).sum()))
    if planner_kind == "operations" and window > deep:
        print(f"planner bench lifelong: a window of {window} is longer than the "
              f"operations' depth ({deep})", file=sys.stderr)
        return 2
    steps = steps or simulation_time(path) or 5000
    if (assigner == "nearest" or service or replicas or session) and referee_bin:
        print("planner bench lifelong: the referee replays the instance's own errand "
              "strategy, not --assigner nearest or a service's", file=sys.stderr)
        return 2
    if replicas:
        from .replicas import Cluster
        with Cluster(replicas) as cluster:
            def kill(t: int) -> None:
                if kill_every and t and t % kill_every == 0:
                    cluster.kill_and_restart((t // kill_every) % replicas)
            return _run_service(inst, steps, step_ms, cluster.urls, out, window, kill,
                                f"-replicas{replicas}" + (f"-kill{kill_every}"
                                                          if kill_every else ""), vda,
                                rollouts)
    if service or session:
        return _run_service(inst, steps, step_ms, service.split(",") if service else None,
                            out, window, vda=vda, rollouts=rollouts)
    print(f"{inst.name}: {len(inst.starts)} robots, {inst.rows}x{inst.cols}, {steps} steps, "
          f"errands by {inst.strategy if assigner == 'instance' else assigner}, "
          f"{step_ms:g} ms per step", file=sys.stderr)
    sim, stats = simulate(inst, steps, step_ms, progress=True, assigner=assigner,
                          window=window, replan=replan, rollouts=rollouts,
                          planner_kind=planner_kind, guidance=guidance, depth=depth, lns=lns,
                          throttle=throttle, path_horizon=path_horizon,
                          table_bytes=table_bytes)
    name = inst.name if assigner == "instance" else f"{inst.name}-{assigner}"
    if planner_kind == "operations":
        if (guidance, depth, lns, throttle, path_horizon) != \
                ("auto", DEPTH, True, 0.0, PATH_HORIZON):
            name += f"-{stats['guidance']}-depth{depth}" + ("" if lns else "-nolns") + \
                (f"-throttle{throttle:g}" if throttle else "") + \
                (f"-horizon{path_horizon}" if lns and path_horizon != PATH_HORIZON else "")
    else:
        name += "-cells"
    if window > 1:
        name += f"-window{window}"
    if replan:
        name += "-replan"
    if rollouts:
        name += f"-rollouts{rollouts}"
    out.mkdir(parents=True, exist_ok=True)
    plan_file = out / f"{name}.json"
    result = sim.output()
    plan_file.write_text(json.dumps(result))
    plot(sim, out / f"{name}.png", name)
    summary = {"instance": inst.name, "step_ms": step_ms, "assigner": assigner,
               "window": window,
               "replan": replan, "rollouts": rollouts,
               "robots": len(inst.starts),
               "errands": sim.finished,
               "errands_per_250_steps": per_250(sim.finished_per_step),
               "all_valid": sim.all_valid, "late_steps": sim.late_steps,
               "invalid_steps": sim.invalid_steps, **stats, "machine": machine()}
    if assigner != "instance":
        summary["oldest_errand_waiting_steps"] = sim.oldest_waiting()
    if referee_bin:
        summary["referee"] = referee(referee_bin, path.resolve(), plan_file.resolve(), steps)
        ref = summary["referee"]
        summary["referee_agrees"] = (ref.get("numTaskFinished") == sim.finished
                                     and ref.get("AllValid") == result["AllValid"])
    _record(out, name, summary)
    return 0 if sim.all_valid and summary.get("referee_agrees", True) else 1


def run_folder(folder: str, steps: int | None, step_ms: float, referee_bin: str | None,
               out: Path, **options) -> int:
    """Every instance JSON in ``folder`` (sorted), one after the other, then one table of
    them all in ``OUT/table.md``; returns the worst exit code."""
    paths = sorted(p for p in Path(folder).glob("*.json") if p.name != "simulation_time.json")
    if not paths:
        print(f"planner bench lifelong: no instance JSON in {folder}", file=sys.stderr)
        return 2
    code = 0
    for p in paths:
        code = max(code, run_instance(str(p), steps, step_ms, referee_bin, out, **options))
    write_table(out)
    return code


def write_table(out: Path) -> None:
    """``OUT/table.md``: one row per run recorded in ``OUT/summary.json``."""
    runs = json.loads((out / "summary.json").read_text())
    rows = ["| run | robots | steps | step ms | planner | errands | AllValid | referee's "
            "errands | step ms median / p99 / max |", "|---|---|---|---|---|---|---|---|---|"]
    for name, r in sorted(runs.items()):
        if "errands" not in r:
            continue
        ref = r.get("referee", {})
        how = r.get("planner", "cells")
        if how == "operations":
            how += (f" ({r['guidance']}, depth {r['depth']}{'' if r['lns'] else ', no LNS'}"
                    + (f", throttle {r['throttle']:g}" if r.get("throttle") else "")
                    + (f", horizon {r['path_horizon']}" if r.get("path_horizon") else "")
                    + ")")
        rows.append(f"| {name} | {r['robots']} | {r['steps']} | {r.get('step_ms', '')} | "
                    f"{how} | {r['errands']} | {r['all_valid']} | "
                    f"{ref.get('numTaskFinished', '–')} ({ref.get('AllValid', '–')}) | "
                    f"{r['step_ms_median']:.1f} / {r['step_ms_p99']:.1f} / "
                    f"{r['step_ms_max']:.1f} |")
    (out / "table.md").write_text("\n".join(rows) + "\n")
