"""``planner bench paper``: the seed paper's experiments on our maps of its kinds.

Tables 1-5 of Cao et al. (Electronics 2026, 15, 2807) on the bundled maps (``maps/``), plus
rows the paper lacks so the comparison is fair (A* with the same redundant point deletion,
and every catalogue algorithm), many seeded random start-goal pairs per map, and the same
on the MovingAI maps. Times are medians of repeated runs after a warm-up.

Every figure the paper's text states (``planner_bench.paper_figures``) is printed beside
the same change measured here, with a verdict and the counts. The references [29] and
[31] are not given: those rows are printed as not reproducible and no other algorithm is
passed off under their names.
"""
from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from tqdm import tqdm

from planner_core.errors import PlanningError
from planner_core.formats import load_map_file
from planner_core.formats.image import decode_image
from planner_core.grid import Grid
from planner_core.planning import plan
from planner_core.render import render_overlay
from . import paper_figures as pf
from .report import machine, markdown_table, median

MAPS_DIR = Path(__file__).resolve().parents[1] / "maps"

#: the paper's headline claims for adaptive A* against traditional A* (abstract)
PAPER_CLAIMS = {"time_reduction_pct": 69.0, "length_reduction_m": 2.66,
                "turn_reduction_pct": 38.1}
NOT_REPRODUCIBLE = "not reproducible (reference not given)"


@dataclass(frozen=True)
class Row:
    """One algorithm row: a catalogue id with explicit options."""
    label: str
    algorithm: str
    options: dict = field(default_factory=dict)

    def key(self) -> str:
        return self.label


BASELINE = Row("A* (Euclidean, paper's baseline)", "astar", {"heuristic": "euclidean"})
ABLATION = [
    BASELINE,
    Row("+ adaptive estimation function", "astar",
        {"heuristic": "euclidean", "weight": "adaptive"}),
    Row("+ distance model", "astar", {"heuristic": "mean_euclid_manhattan"}),
    Row("+ redundant point deletion", "astar",
        {"heuristic": "euclidean", "smoothing": "redundant_point_deletion"}),
    Row("adaptive A* (all three)", "adaptive_astar", {}),
]
PAPER_ROWS = [BASELINE, Row("Dijkstra", "dijkstra"),
              Row("Bidirectional A* (optimal stopping rule)", "bidirectional_astar"),
              Row("Adaptive A* (the paper)", "adaptive_astar")]
FAIR_ROWS = [Row("A* (Euclidean) + redundant point deletion", "astar",
                 {"heuristic": "euclidean", "smoothing": "redundant_point_deletion"}),
             Row("A* (octile)", "astar"), Row("Weighted A* (w = 1.5)", "weighted_astar"),
             Row("JPS", "jps"), Row("Theta*", "theta_star")]
COMPARISON = PAPER_ROWS + FAIR_ROWS
PHANTOMS = ["Chen et al. [29]", "Zhang et al. [31]"]
METRICS = ("time_ms", "length", "grid_path_length", "expanded_nodes", "turns_ge_45",
           "waypoints")


@dataclass
class PaperMap:
    id: str
    name: str
    grid: Grid
    start: tuple[int, int]
    goal: tuple[int, int]


def bundled_maps(maps_dir: Path = MAPS_DIR) -> dict[str, PaperMap]:
    out = {}
    for meta_path in sorted(maps_dir.glob("*.json")):
        meta = json.loads(meta_path.read_text())
        grid = decode_image((maps_dir / meta["image"]).read_bytes(),
                            resolution=meta.get("resolution"))
        out[meta["id"]] = PaperMap(meta["id"], meta["name"], grid,
                                   (meta["start"]["x"], meta["start"]["y"]),
                                   (meta["goal"]["x"], meta["goal"]["y"]))
    return out


def measure(grid: Grid, start, goal, row: Row, repeats: int) -> dict[str, Any]:
    """One row on one query: metrics of the path, time as the median of ``repeats`` runs
    after one warm-up run."""
    try:
        res = plan(grid, start, goal, row.algorithm, **row.options)
    except PlanningError as e:
        return {"status": e.code}
    times = [res.metrics.planning_time_ms]
    for _ in range(repeats - 1):
        times.append(plan(grid, start, goal, row.algorithm, **row.options).metrics.planning_time_ms)
    m = res.metrics
    return {"status": "ok", "time_ms": median(times), "length": m.length,
            "grid_path_length": m.grid_path_length, "expanded_nodes": m.expanded_nodes,
            "turns_ge_45": m.turns_ge_45, "waypoints": m.waypoints}


def random_pairs(grid: Grid, n: int, seed: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n`` seeded start-goal pairs of free cells joined by a path (any algorithm here)."""
    sg = grid.search_grid()
    labels = sg.components(8, False)
    rng = np.random.default_rng(seed)
    ys, xs = np.nonzero(~grid.blocked)
    pairs = []
    while len(pairs) < n:
        i, j = rng.integers(len(xs), size=2)
        a, b = (int(xs[i]), int(ys[i])), (int(xs[j]), int(ys[j]))
        if a != b and labels[sg.index(*a)] == labels[sg.index(*b)]:
            pairs.append((a, b))
    return pairs


def nearest_free(grid: Grid, p: tuple[int, int], other: tuple[int, int]) -> tuple[int, int]:
    """``p`` if it is free, else the nearest free cell (Euclidean; ties: smallest y, then x)
    that a path joins to ``other`` when ``other`` is free."""
    x, y = min(max(p[0], 0), grid.width - 1), min(max(p[1], 0), grid.height - 1)
    if not grid.blocked[y, x]:
        return x, y
    free = ~grid.blocked
    if not grid.blocked[other[1], other[0]]:
        sg = grid.search_grid()
        labels = sg.components(8, False)
        inner = labels.reshape(sg.height + 2, sg.width + 2)[1:-1, 1:-1]
        free &= inner == labels[sg.index(*other)]
    ys, xs = np.nonzero(free)
    i = np.lexsort((xs, ys, (xs - x) ** 2 + (ys - y) ** 2))[0]
    return int(xs[i]), int(ys[i])


class Runner:
    def __init__(self, repeats: int):
        self.repeats = repeats
        self.rows: list[dict] = []
        #: (map, pair name, row label) -> measurement, for the paper's figures
        self.measured: dict[tuple[str, str, str], dict] = {}

    def table(self, table: str, pm_name: str, grid: Grid, pairs, rows: list[Row],
              progress: str, names: list[str] | None = None) -> dict[str, list[dict]]:
        """Measure ``rows`` on every pair; returns label -> per-pair results. With
        ``names`` (one per pair), the paper's figures can look the measurements up."""
        out: dict[str, list[dict]] = {r.label: [] for r in rows}
        for k, (s, g) in enumerate(tqdm(pairs, desc=progress, leave=False)):
            for r in rows:
                key = (pm_name, names[k], r.label) if names else None
                m = self.measured.get(key) if key else None
                if m is None:
                    m = measure(grid, s, g, r, self.repeats)
                if key:
                    self.measured[key] = m
                out[r.label].append(m)
                rec = {"table": table, "map": pm_name, "start": list(s), "goal": list(g),
                       "label": r.label, "algorithm": r.algorithm, "options": r.options,
                       **m}
                self.rows.append(rec)
        return out


def _single_table(results: dict[str, list[dict]], phantoms: bool) -> str:
    head = ["algorithm", "time (ms)", "length (m)", "grid path (m)", "expanded", "turns ≥45°",
            "waypoints"]
    body = []
    for label, ms in results.items():
        m = ms[0]
        if m["status"] != "ok":
            body.append([label, m["status"]] + [""] * 5)
            continue
        body.append([label, m["time_ms"], m["length"], m["grid_path_length"],
                     m["expanded_nodes"], m["turns_ge_45"], m["waypoints"]])
    if phantoms:
        for p in PHANTOMS:
            body.append([p, NOT_REPRODUCIBLE, "", "", "", "", ""])
    return markdown_table(head, body)


def _stats_table(results: dict[str, list[dict]]) -> tuple[str, dict]:
    head = ["algorithm", "ok", "time ms (mean / median)", "length (mean / median)",
            "expanded (mean / median)", "turns ≥45° (mean / median)", "excess over optimal (%)"]
    body, data = [], {}
    base = [m.get("grid_path_length") for m in results["A* (octile)"]] \
        if "A* (octile)" in results else None
    for label, ms in results.items():
        ok = [m for m in ms if m["status"] == "ok"]
        if not ok:
            body.append([label, "0"] + [""] * 5)
            continue
        st = {k: (float(np.mean([m[k] for m in ok])), median([m[k] for m in ok]))
              for k in ("time_ms", "length", "expanded_nodes", "turns_ge_45")}
        excess = None
        if base is not None:
            pairs = [(m["length"], b) for m, b in zip(ms, base) if m["status"] == "ok" and b]
            excess = float(np.mean([(a / b - 1) * 100 for a, b in pairs]))
        data[label] = {**{k: {"mean": v[0], "median": v[1]} for k, v in st.items()},
                       "ok": len(ok), "queries": len(ms), "excess_over_optimal_pct": excess}
        body.append([label, f"{len(ok)}/{len(ms)}"] +
                    [f"{v[0]:.3f} / {v[1]:.3f}" for v in st.values()] + [excess])
    return markdown_table(head, body), data


def _claims(results: dict[str, list[dict]]) -> dict[str, float]:
    """Our figures for the paper's headline claims: adaptive A* against Euclidean A*."""
    base = results[BASELINE.label]
    ada = results["Adaptive A* (the paper)"] if "Adaptive A* (the paper)" in results \
        else results["adaptive A* (all three)"]
    both = [(b, a) for b, a in zip(base, ada) if b["status"] == a["status"] == "ok"]
    if not both:
        return {}
    t_b = sum(b["time_ms"] for b, _ in both)
    t_a = sum(a["time_ms"] for _, a in both)
    turns_b = sum(b["turns_ge_45"] for b, _ in both)
    turns_a = sum(a["turns_ge_45"] for _, a in both)
    return {"time_reduction_pct": (1 - t_a / t_b) * 100,
            "length_reduction_m": float(np.mean([b["length"] - a["length"] for b, a in both])),
            "turn_reduction_pct": (1 - turns_a / turns_b) * 100 if turns_b else 0.0,
            "expansion_reduction_pct": (1 - sum(a["expanded_nodes"] for _, a in both)
                                        / sum(b["expanded_nodes"] for b, _ in both)) * 100}


def _shortest_smoothest(results: dict[str, list[dict]]) -> dict[str, Any]:
    ok = {k: v[0] for k, v in results.items() if v[0]["status"] == "ok"}
    shortest = min(ok, key=lambda k: ok[k]["length"])
    smoothest = min(ok, key=lambda k: (ok[k]["turns_ge_45"], ok[k]["length"]))
    return {"shortest": shortest, "smoothest": smoothest}


def figures(fig_dir: Path, pm: PaperMap, results: dict[str, list[dict]]) -> list[Path]:
    """Side-by-side paths (like the paper's Figures 6-12) and bar charts per algorithm."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig_dir.mkdir(parents=True, exist_ok=True)
    labels = [k for k, v in results.items() if v[0]["status"] == "ok"]
    paths = fig_dir / f"{pm.id}-paths.png"
    titles = [f"{k}: {results[k][0]['length']:.2f} m, {results[k][0]['turns_ge_45']} turns"
              for k in labels]
    # re-plan with the expanded cells recorded, for the picture only
    pics = []
    for k in labels:
        row = next(x for x in COMPARISON + ABLATION if x.label == k)
        pics.append(plan(pm.grid, pm.start, pm.goal, row.algorithm, expanded_mask=True,
                         **row.options))
    per_line = 3
    tiles = [Image.open(io.BytesIO(render_overlay(pm.grid, pics[i:i + per_line],
                                                  titles[i:i + per_line])))
             for i in range(0, len(pics), per_line)]
    sheet = Image.new("RGB", (max(t.width for t in tiles), sum(t.height for t in tiles)),
                      (250, 250, 252))
    y = 0
    for t in tiles:
        sheet.paste(t, (0, y))
        y += t.height
    sheet.save(paths)
    bars = fig_dir / f"{pm.id}-metrics.png"
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.8))
    for ax, (key, title) in zip(axes, [("time_ms", "planning time (ms)"),
                                       ("expanded_nodes", "expanded nodes"),
                                       ("length", "path length (m)"),
                                       ("turns_ge_45", "turns ≥ 45°")]):
        vals = [results[k][0][key] for k in labels]
        ax.barh(range(len(labels)), vals, color="#4a78c2")
        ax.set_yticks(range(len(labels)))
        ax.set_yticklabels(labels if ax is axes[0] else [""] * len(labels), fontsize=8)
        ax.invert_yaxis()
        ax.set_title(title)
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(f"{pm.name}: start {pm.start}, goal {pm.goal}")
    fig.tight_layout()
    fig.savefig(bars, dpi=90)
    plt.close(fig)
    return [paths, bars]


def _pair_cells(res: dict[str, list[dict]], i: int, rows: list[Row]) -> list[str]:
    cells = []
    for r in rows:
        m = res[r.label][i]
        cells.append(m["status"] if m["status"] != "ok" else
                     f"{m['time_ms']:.3f} ms, {m['length']:.2f} m, "
                     f"{m['expanded_nodes']} exp, {m['turns_ge_45']} turns")
    return cells


def _table5(runner: Runner, pm: PaperMap, size: str, label: str) -> list[str]:
    """Table 5 on the paper's own pairs (mapped to our cells; a blocked cell moved to the
    nearest free one, and said so), then seeded random pairs as an extra table."""
    pairs, names, notes = [], [], []
    for name, (ps, pg) in pf.TABLE5_PAIRS[size].items():
        s, g = pf.to_cell(ps), pf.to_cell(pg)
        s2 = nearest_free(pm.grid, s, g)
        g2 = nearest_free(pm.grid, g, s2)
        for was, now in ((s, s2), (g, g2)):
            if was != now:
                notes.append(f"{was} is blocked on our map: moved to the nearest free cell "
                             f"{now}.")
        pairs.append((s2, g2))
        names.append(name)
    res = runner.table("table5", pm.id, pm.grid, pairs, PAPER_ROWS, f"table 5 {pm.id}",
                       names)
    paper_pairs = [f"{name}: paper {ps} → {pg}, ours {s} → {g}"
                   for (name, (ps, pg)), (s, g) in zip(pf.TABLE5_PAIRS[size].items(), pairs)]
    md = [f"### Table 5, {label}: the paper's pairs (its 1-based (i, j) is our 0-based "
          "(i − 1, j − 1), the rule that makes its start (2, 2) our (1, 1))", ""]
    md += [" ".join(notes), ""] if notes else []
    md += [markdown_table(["pair", *[r.label for r in PAPER_ROWS]],
                          [[paper_pairs[i]] + _pair_cells(res, i, PAPER_ROWS)
                           for i in range(len(pairs))]), ""]
    extra = random_pairs(pm.grid, 4, seed=5)
    res = runner.table("table5_seeded", pm.id, pm.grid, extra, PAPER_ROWS,
                       f"table 5 seeded {pm.id}")
    md += [f"### Table 5 (extra), {label}: 4 seeded random pairs", "",
           markdown_table(["pair", *[r.label for r in PAPER_ROWS]],
                          [[f"{s} → {g}"] + _pair_cells(res, i, PAPER_ROWS)
                           for i, (s, g) in enumerate(extra)]), ""]
    return md


TIME_NOTE = ("The paper times MATLAB, where a search's time roughly follows the nodes it "
             "expands; our kernels are compiled, so a query's fixed cost and the open list's "
             "kind (adaptive A* needs a binary heap, A* runs on a radix heap) weigh as much as "
             "the expansions, and our change in expansions is the like-for-like comparison "
             "for the paper's time figures.")


def figures_markdown(records: list[dict], totals: dict[str, int]) -> list[str]:
    """The side-by-side tables, one per paper table, and the counts."""
    md = ["### The paper's figures beside ours", "",
          f"Each figure is the change the paper states, set beside the same change here "
          f"(same rows, same kind of pair). Direction: the same sign (\"unchanged\" and "
          f"\"similar\": ours within ±{pf.SAME_PCT:g} %). Size: the same sign and within a "
          f"factor of {pf.SIZE_FACTOR:g} of the paper's. Times in seconds, lengths in "
          "metres. " + TIME_NOTE, "",
          f"**{totals['direction']} of {totals['judged']} of the paper's figures reproduced "
          f"in direction, {totals['size']} of {totals['with_size']} in size.** Its "
          f"{totals['time_figures']} time figures against our change in expansions: "
          f"{totals['time_vs_expansions_direction']} in direction, "
          f"{totals['time_vs_expansions_size']} in size.", ""]
    head = ["figure", "maps, pair", "compared", "paper", "paper change", "ours",
            "our change", "direction", "size", "our change in expansions (time figures)"]
    for table in dict.fromkeys(r["table"] for r in records):
        body = []
        for r in records:
            if r["table"] != table:
                continue
            pc = r["paper_change"]
            pc = ("–" if pc is None else " or ".join(
                pf._fmt_change(r["kind"], r["metric"], v)
                for v in (pc if isinstance(pc, (list, tuple)) else (pc,))))
            if r["kind"] in ("same", "down", "up", "claim"):
                pc = {"same": "≈ 0", "down": "decrease", "up": "increase",
                      "claim": "holds"}[r["kind"]]
            exp = r.get("our_expansion_change")
            body.append([r["metric"], f"{', '.join(r['maps'])} ({r['pair']})",
                         f"{r['test']} vs {r['base']}", r["paper"], pc,
                         r["ours"] or "not measured", r.get("our_change_text", "–"),
                         pf.verdict(r["direction"]), pf.verdict(r["size"]),
                         "–" if exp is None else
                         f"{exp:+.1f} % ({pf.verdict(r['expansion_direction'])}, "
                         f"{pf.verdict(r['expansion_size'])})"])
        md += [f"#### {table}", "", markdown_table(head, body), ""]
    md += ["Rows the paper compares with but does not identify: " + ", ".join(
        f"{p} — {NOT_REPRODUCIBLE}" for p in PHANTOMS) + ".", ""]
    return md


def run(out: Path, movingai: Path, queries: int | None, quick: bool,
        figures_dir: Path | None = None) -> int:
    n_random = queries or (10 if quick else 100)
    repeats = 2 if quick else 7
    maps = bundled_maps()
    runner = Runner(repeats)
    report = {"machine": machine(), "repeats": repeats, "random_pairs": n_random,
              "paper_claims": PAPER_CLAIMS, "claims": {}, "stats": {},
              "shortest_smoothest": {},
              "phantom_rows": [{"label": p, "status": NOT_REPRODUCIBLE} for p in PHANTOMS]}
    md = ["## Paper reproduction (`planner bench paper`)", "",
          f"Times: median of {repeats} runs after a warm-up (ms; random pairs: median of "
          f"{min(3, repeats)}). Lengths in metres (1 m cells). The paper's own figures "
          "stand beside ours in the side-by-side tables below.", ""]
    # warm-up: compile every kernel once before anything is timed
    for pm in maps.values():
        for r in COMPARISON + ABLATION:
            measure(pm.grid, pm.start, pm.goal, r, 1)
        break
    kinds = {"paper-outdoor-30": "30×30", "paper-maze-60": "60×60", "paper-solar-100": "100×100"}
    for mid in ("paper-outdoor-30", "paper-maze-60"):
        pm = maps[mid]
        res = runner.table("table1", mid, pm.grid, [(pm.start, pm.goal)], ABLATION,
                           f"table 1 {mid}", ["main"])
        md += [f"### Table 1 (ablation), {kinds[mid]} {pm.name}, {pm.start} → {pm.goal}", "",
               _single_table(res, False), ""]
    fig_dir = figures_dir or (out / "figures")
    written = []
    for k, mid in enumerate(("paper-outdoor-30", "paper-maze-60", "paper-solar-100")):
        pm = maps[mid]
        res = runner.table(f"table{2 + k}", mid, pm.grid, [(pm.start, pm.goal)], COMPARISON,
                           f"table {2 + k} {mid}", ["main"])
        report["claims"][mid] = _claims(res)
        report["shortest_smoothest"][mid] = _shortest_smoothest(res)
        md += [f"### Table {2 + k}, {kinds[mid]} {pm.name}, {pm.start} → {pm.goal}", "",
               _single_table(res, True), ""]
        written += figures(fig_dir, pm, res)
    for size, mid in (("30", "paper-outdoor-30"), ("60", "paper-maze-60")):
        md += _table5(runner, maps[mid], size, kinds[mid])
    records = pf.evaluate(runner.measured, [r.label for r in PAPER_ROWS])
    totals = pf.counts(records)
    report["paper_figures"], report["paper_figure_counts"] = records, totals
    md += figures_markdown(records, totals)
    many = dict(maps)
    if movingai.is_dir() and not quick:
        for p in sorted(movingai.glob("*.map")):
            g = load_map_file(p)
            many[f"movingai-{p.stem}"] = PaperMap(p.stem, p.stem, g, (0, 0), (0, 0))
    all_rows = COMPARISON
    for mid, pm in many.items():
        pairs = random_pairs(pm.grid, n_random, seed=11)
        runner.repeats = min(3, repeats)   # per pair: median of 3, so one pause is no outlier
        res = runner.table("random_pairs", mid, pm.grid, pairs, all_rows, f"pairs {mid}")
        runner.repeats = repeats
        table, data = _stats_table(res)
        report["stats"][mid] = data
        report["claims"][f"{mid} (random pairs)"] = _claims(res)
        md += [f"### {mid}: {n_random} seeded random pairs ({pm.grid.width}×{pm.grid.height})",
               "", table, ""]
    abstract = {f.metric: f for f in pf.FIGURES if f.table == "Abstract"}

    def against(metric: str, change: float | None) -> str:
        d, z = pf._agrees(abstract[metric], change)
        return f"{pf.verdict(d)}, {pf.verdict(z)}"

    claim_rows = [["paper (abstract, mean of its three maps)", -PAPER_CLAIMS["time_reduction_pct"],
                   "", -PAPER_CLAIMS["length_reduction_m"], "",
                   -PAPER_CLAIMS["turn_reduction_pct"], "", None]]
    for k, v in report["claims"].items():
        if v:
            t, ln, tu = (-v["time_reduction_pct"], -v["length_reduction_m"],
                         -v["turn_reduction_pct"])
            claim_rows.append([k, t, against("time", t), ln, against("length", ln), tu,
                               against("turns", tu), -v["expansion_reduction_pct"]])
    md += ["### The paper's claims against ours (adaptive A* vs Euclidean A*, change against "
           "change)", "",
           "Changes: negative is a reduction. Agrees: direction, size (as above).", "",
           markdown_table(
               ["map / setting", "time change (%)", "agrees", "length change (m)", "agrees",
                "≥45° turn change (%)", "agrees", "expansion change (%)"], claim_rows), "",
           "Shortest and smoothest rows per map (single pair): " + "; ".join(
               f"{k}: shortest {v['shortest']}, smoothest {v['smoothest']}"
               for k, v in report["shortest_smoothest"].items()), ""]
    out.mkdir(parents=True, exist_ok=True)
    report["rows"] = runner.rows
    report["figures"] = [str(p) for p in written]
    (out / "results.json").write_text(json.dumps(report, indent=1, default=float))
    (out / "paper.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0
