"""The paper reproduction's report: its tables, the figures the paper's text states beside
ours, and the overlay figures."""
from __future__ import annotations


import io
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from planner_core.planning import plan
from planner_core.render import render_overlay
from . import paper_figures as pf
from .paper_measure import (ABLATION, BASELINE, COMPARISON, NOT_REPRODUCIBLE, PAPER_ROWS,
                            PHANTOMS, PaperMap, Row, Runner, nearest_free, random_pairs)
from .report import markdown_table, median

def single_table(results: dict[str, list[dict]], phantoms: bool) -> str:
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


def stats_table(results: dict[str, list[dict]]) -> tuple[str, dict]:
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


def claims(results: dict[str, list[dict]]) -> dict[str, float]:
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


def shortest_smoothest(results: dict[str, list[dict]]) -> dict[str, Any]:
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


def table5(runner: Runner, pm: PaperMap, size: str, label: str) -> list[str]:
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
