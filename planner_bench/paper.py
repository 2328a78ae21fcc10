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

import json
from pathlib import Path

from planner_core.formats import load_map_file

from . import paper_figures as pf
from .paper_measure import (ABLATION, COMPARISON, NOT_REPRODUCIBLE, PAPER_CLAIMS, PAPER_ROWS,
                            PHANTOMS, PaperMap, Runner, bundled_maps, measure, random_pairs)
from .paper_report import (claims, figures, figures_markdown, shortest_smoothest,
                           single_table, stats_table, table5)
from .report import machine, markdown_table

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
               single_table(res, False), ""]
    fig_dir = figures_dir or (out / "figures")
    written = []
    for k, mid in enumerate(("paper-outdoor-30", "paper-maze-60", "paper-solar-100")):
        pm = maps[mid]
        res = runner.table(f"table{2 + k}", mid, pm.grid, [(pm.start, pm.goal)], COMPARISON,
                           f"table {2 + k} {mid}", ["main"])
        report["claims"][mid] = claims(res)
        report["shortest_smoothest"][mid] = shortest_smoothest(res)
        md += [f"### Table {2 + k}, {kinds[mid]} {pm.name}, {pm.start} → {pm.goal}", "",
               single_table(res, True), ""]
        written += figures(fig_dir, pm, res)
    for size, mid in (("30", "paper-outdoor-30"), ("60", "paper-maze-60")):
        md += table5(runner, maps[mid], size, kinds[mid])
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
        table, data = stats_table(res)
        report["stats"][mid] = data
        report["claims"][f"{mid} (random pairs)"] = claims(res)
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
