"""The figures the paper's text states (``../shared/paper-figures.md``), each set beside
the same change measured here, with a verdict.

A figure is a *change* (adaptive A* against A*, one improvement against A*, A* against
Dijkstra), since absolute values on different maps say little; the paper's absolute values
are printed beside ours where it gives them. Kinds of change:

- ``pct``: relative change in percent (time, nodes, turns);
- ``diff``: difference in the metric's unit (metres of length, number of turns);
- ``same``: "basically unchanged" or "similar": agrees when ours is within ±SAME_PCT %;
- ``down`` / ``up``: a direction without a figure ("substantially diminished", "longer");
- ``claim``: adaptive A*'s path is both the shortest and the smoothest of the rows.

Verdicts: *direction* is the same sign (or, for ``same``, within the band); *size* is
the same sign and ours within a factor of SIZE_FACTOR of the paper's (``pct`` and ``diff``
only).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: "unchanged" and "similar" hold when our change is within this many percent
SAME_PCT = 20.0
#: a change agrees in size when ours is within this factor of the paper's (same sign)
SIZE_FACTOR = 2.0

A_STAR = "A* (Euclidean, paper's baseline)"
ADAPTIVE = "Adaptive A* (the paper)"
DIJKSTRA = "Dijkstra"
BIDIRECTIONAL = "Bidirectional A* (optimal stopping rule)"
EST = "+ adaptive estimation function"
DIST = "+ distance model"
RPD = "+ redundant point deletion"

#: the metric's key in our measurements, and how a value is printed
METRICS = {"time": ("time_ms", lambda v: f"{v / 1000.0:.6f} s"),
           "length": ("length", lambda v: f"{v:.2f} m"),
           "nodes": ("expanded_nodes", lambda v: f"{v:.0f}"),
           "turns": ("turns_ge_45", lambda v: f"{v:.0f}")}
#: the three bundled maps of the paper's kinds
MAPS = {"30": "paper-outdoor-30", "60": "paper-maze-60", "100": "paper-solar-100"}


@dataclass(frozen=True)
class Figure:
    """One stated change: ``test`` against ``base`` (row labels) for ``metric`` on the
    ``pair`` ("main", "swapped", "random") of ``maps`` (several: the change averaged)."""
    id: str
    table: str
    maps: tuple[str, ...]
    pair: str
    metric: str
    base: str
    test: str
    kind: str
    #: the change in its kind's unit (percent, metres, turns); a tuple: several readings
    change: float | tuple[float, ...] | None
    #: the paper's words, as printed
    text: str
    #: the paper's absolute values (base, test) in seconds, metres, nodes or turns
    values: tuple[float | None, float | None] = (None, None)


def _f(id, table, size, pair, metric, base, test, kind, change, text, values=(None, None)):
    return Figure(id, table, tuple(MAPS[s] for s in size.split("+")), pair, metric, base,
                  test, kind, change, text, values)


FIGURES: list[Figure] = [
    _f("abstract-time", "Abstract", "30+60+100", "main", "time", A_STAR, ADAPTIVE, "pct",
       -69.0, "planning time −69 %"),
    _f("abstract-length", "Abstract", "30+60+100", "main", "length", A_STAR, ADAPTIVE,
       "diff", -2.66, "path length −2.66 m"),
    _f("abstract-turns", "Abstract", "30+60+100", "main", "turns", A_STAR, ADAPTIVE, "pct",
       -38.1, "turns ≥ 45° −38.1 %"),
    _f("t1-30-est-time", "Table 1", "30", "main", "time", A_STAR, EST, "pct", -25.0,
       "0.04 s → 0.03 s (−25 %)", (0.04, 0.03)),
    _f("t1-30-est-nodes", "Table 1", "30", "main", "nodes", A_STAR, EST, "pct",
       (-13.8, -86.2), "\"dropped to 86.2 %\" (read as −13.8 % or −86.2 %)"),
    _f("t1-30-est-length", "Table 1", "30", "main", "length", A_STAR, EST, "same", 0.0,
       "about 40 m, basically unchanged", (40.0, 40.0)),
    _f("t1-30-dist-time", "Table 1", "30", "main", "time", A_STAR, DIST, "pct", -50.0,
       "0.04 s → 0.02 s (−50 %)", (0.04, 0.02)),
    _f("t1-30-dist-nodes", "Table 1", "30", "main", "nodes", A_STAR, DIST, "pct", -65.4,
       "nodes −65.4 %"),
    _f("t1-30-rpd-turns", "Table 1", "30", "main", "turns", A_STAR, RPD, "pct", -44.4,
       "9 → 5 (−44.4 %)", (9, 5)),
    _f("t1-30-rpd-length", "Table 1", "30", "main", "length", A_STAR, RPD, "diff", -1.67,
       "length −1.67 m"),
    _f("t1-60-est-time", "Table 1", "60", "main", "time", A_STAR, EST, "pct", -50.0,
       "planning time −50 %"),
    _f("t1-60-rpd-turns", "Table 1", "60", "main", "turns", A_STAR, RPD, "down", None,
       "turns \"substantially diminished\""),
    _f("t2-30-time", "Table 2", "30", "main", "time", A_STAR, ADAPTIVE, "pct", -75.0,
       "0.04 s → 0.01 s (−75 %)", (0.04, 0.01)),
    _f("t2-30-length", "Table 2", "30", "main", "length", A_STAR, ADAPTIVE, "diff", -0.69,
       "40.41 m → 39.72 m (−0.69 m)", (40.41, 39.72)),
    _f("t2-30-nodes", "Table 2", "30", "main", "nodes", A_STAR, ADAPTIVE, "pct", -72.3,
       "130 → 36 (−72.3 %)", (130, 36)),
    _f("t2-30-turns", "Table 2", "30", "main", "turns", A_STAR, ADAPTIVE, "diff", -2.0,
       "9 → 7 (−2)", (9, 7)),
    _f("t2-30-dijkstra-nodes", "Table 2", "30", "main", "nodes", DIJKSTRA, A_STAR, "pct",
       -79.4, "Dijkstra 632 → A* 130 (−79.4 %)", (632, 130)),
    _f("t2-30-dijkstra-time", "Table 2", "30", "main", "time", DIJKSTRA, A_STAR, "pct",
       -71.4, "Dijkstra 0.14 s → A* 0.04 s (−71.4 %)", (0.14, 0.04)),
    _f("t2-30-bidir-time", "Table 2", "30", "main", "time", A_STAR, BIDIRECTIONAL, "same",
       0.0, "bidirectional A* \"similar to A*\" in time"),
    _f("t2-30-bidir-turns", "Table 2", "30", "main", "turns", A_STAR, BIDIRECTIONAL, "same",
       0.0, "bidirectional A* \"similar to A*\" in turns"),
    _f("t2-30-bidir-length", "Table 2", "30", "main", "length", A_STAR, BIDIRECTIONAL, "up",
       None, "bidirectional A* longer"),
    _f("t3-60-best", "Table 3", "60", "main", "length", A_STAR, ADAPTIVE, "claim", None,
       "adaptive A* \"both the shortest and the smoothest\""),
    _f("t4-100-best", "Table 4", "100", "main", "length", A_STAR, ADAPTIVE, "claim", None,
       "adaptive A* \"both the shortest and the smoothest\""),
]
for _size, _figs in (("30", ("−66.7 %", -66.7, "−0.38 m", -0.38, "−86.8 %", -86.8, -7)),
                     ("60", ("−88.9 %", -88.9, "−3.27 m", -3.27, "−86.3 %", -86.3, -12))):
    FIGURES += [
        _f(f"t5-{_size}-swapped-time", "Table 5", _size, "swapped", "time", A_STAR, ADAPTIVE,
           "pct", _figs[1], f"time {_figs[0]}"),
        _f(f"t5-{_size}-swapped-length", "Table 5", _size, "swapped", "length", A_STAR,
           ADAPTIVE, "diff", _figs[3], f"length {_figs[2]}"),
        _f(f"t5-{_size}-swapped-nodes", "Table 5", _size, "swapped", "nodes", A_STAR,
           ADAPTIVE, "pct", _figs[5], f"nodes {_figs[4]}"),
        _f(f"t5-{_size}-swapped-turns", "Table 5", _size, "swapped", "turns", A_STAR,
           ADAPTIVE, "diff", _figs[6], f"turns ≥ 45° −{-_figs[6]}"),
    ] + [_f(f"t5-{_size}-random-{m}", "Table 5", _size, "random", m, A_STAR, ADAPTIVE,
            "down", None, "\"all path assessment metrics ... show enhancement\"")
         for m in METRICS]

#: the paper's Table 5 pairs, 1-based (i, j), per map size
TABLE5_PAIRS = {"30": {"swapped": ((28, 28), (2, 2)), "random": ((4, 24), (29, 2))},
                "60": {"swapped": ((58, 58), (2, 2)), "random": ((4, 54), (59, 2))}}


def to_cell(p: tuple[int, int]) -> tuple[int, int]:
    """The paper's 1-based MATLAB cell (i, j) as our 0-based (x, y): (i − 1, j − 1), the
    rule that makes its start (2, 2) our (1, 1)."""
    return p[0] - 1, p[1] - 1


def _change(kind: str, base: float, test: float) -> float | None:
    if kind == "diff":
        return test - base
    return (test / base - 1.0) * 100.0 if base else None


def _fmt_change(kind: str, metric: str, v: float | None) -> str:
    if v is None:
        return "–"
    if kind == "diff":
        return f"{v:+.2f} m" if metric == "length" else f"{v:+.0f}"
    return f"{v:+.1f} %"


def _agrees(f: Figure, ours: float | None) -> tuple[bool | None, bool | None]:
    """(direction, size) verdicts for our change ``ours`` (size None: not applicable)."""
    if ours is None:
        return None, None
    if f.kind == "same":
        ok = abs(ours) <= SAME_PCT
        return ok, None
    if f.kind in ("down", "up"):
        return (ours < 0) if f.kind == "down" else (ours > 0), None
    readings = f.change if isinstance(f.change, tuple) else (f.change,)
    direction = any((ours > 0) == (r > 0) and ours != 0 for r in readings)
    size = any((ours > 0) == (r > 0) and ours != 0 and
               1.0 / SIZE_FACTOR <= ours / r <= SIZE_FACTOR for r in readings)
    return direction, size


def evaluate(measured: dict[tuple[str, str, str], dict[str, Any]],
             best_rows: list[str]) -> list[dict[str, Any]]:
    """Every figure beside ours. ``measured[(map, pair, row label)]`` is a measurement of
    :func:`planner_bench.paper.measure`; ``best_rows`` the labels the ``claim`` figures
    compare among."""
    out = []
    for f in FIGURES:
        key, show = METRICS[f.metric]
        rec: dict[str, Any] = {"id": f.id, "table": f.table, "maps": list(f.maps),
                               "pair": f.pair, "metric": f.metric, "base": f.base,
                               "test": f.test, "kind": f.kind, "paper": f.text,
                               "paper_change": f.change, "paper_values": list(f.values)}
        got = [(measured.get((m, f.pair, f.base)), measured.get((m, f.pair, f.test)))
               for m in f.maps]
        if any(b is None or t is None or b["status"] != "ok" or t["status"] != "ok"
               for b, t in got):
            rec.update(ours=None, our_change=None, direction=None, size=None)
            out.append(rec)
            continue
        if f.kind == "claim":
            m = f.maps[0]
            rows = {r: measured[(m, f.pair, r)] for r in best_rows
                    if measured.get((m, f.pair, r), {}).get("status") == "ok"}
            shortest = min(rows, key=lambda r: rows[r]["length"])
            smoothest = min(rows, key=lambda r: rows[r]["turns_ge_45"])
            t = rows[f.test]
            holds = (t["length"] <= rows[shortest]["length"] + 1e-9 and
                     t["turns_ge_45"] <= rows[smoothest]["turns_ge_45"])
            rec.update(ours=f"shortest: {shortest}; smoothest: {smoothest}",
                       our_change=None, direction=holds, size=None)
            out.append(rec)
            continue
        # a direction or a band is judged in percent (in the unit when a base is 0)
        kind = f.kind if f.kind in ("pct", "diff") else (
            "pct" if all(b[key] for b, _ in got) else "diff")
        changes = [_change(kind, b[key], t[key]) for b, t in got]
        ours = None if None in changes else sum(changes) / len(changes)
        direction, size = _agrees(f, ours)
        b, t = got[0]
        shown = (f"{show(b[key])} → {show(t[key])}" if len(got) == 1 else
                 f"mean of {len(got)} maps")
        rec.update(ours=shown, our_change=ours, our_change_kind=kind,
                   our_change_text=_fmt_change(kind, f.metric, ours),
                   direction=direction, size=size)
        if f.metric == "time":       # MATLAB time follows expansions: set it against ours
            nodes = [_change("pct", b["expanded_nodes"], t["expanded_nodes"]) for b, t in got]
            exp = None if None in nodes else sum(nodes) / len(nodes)
            rec.update(our_expansion_change=exp,
                       expansion_direction=_agrees(f, exp)[0],
                       expansion_size=_agrees(f, exp)[1])
        out.append(rec)
    return out


def counts(records: list[dict[str, Any]]) -> dict[str, int]:
    """How many figures agree in direction (of those judged) and in size (of those with a
    size), and the time figures judged against our expansions instead."""
    judged = [r for r in records if r["direction"] is not None]
    sized = [r for r in judged if r["size"] is not None]
    timed = [r for r in records if r.get("expansion_direction") is not None]
    return {"figures": len(records), "judged": len(judged),
            "direction": sum(bool(r["direction"]) for r in judged),
            "with_size": len(sized), "size": sum(bool(r["size"]) for r in sized),
            "time_figures": len(timed),
            "time_vs_expansions_direction": sum(bool(r["expansion_direction"]) for r in timed),
            "time_vs_expansions_size": sum(bool(r["expansion_size"]) for r in timed)}


def verdict(v: bool | None) -> str:
    return "–" if v is None else ("yes" if v else "no")
