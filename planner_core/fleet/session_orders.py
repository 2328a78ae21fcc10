"""VDA 5050 orders of a fleet session's steps (:mod:`.session`), and ``state`` messages as its observations.

A session made with ``vda5050`` answers every step with one order message per robot:

- robot r's order is ``{fleet}-{r}-{k}``; each step sends its next update, so that
  ``orderUpdateId`` (steps since the order began) and ``headerId`` count up by one per
  message and robot. A session's ``headers`` (``{"from": step, "first": [id per
  robot]}``, set by whoever keeps the robots' header counters: :func:`take_headers`)
  make robot i's ``headerId`` at step t ``first[i] + t - from``, for
  :data:`HEADER_BLOCK` steps; without them it is the step;
- an update begins at the previous base's last node (the stitching node: the same
  ``nodeId`` and ``sequenceId``), releases the node the step's first action reaches (the
  base holds what the step answer makes safe whatever the other robots' delays), and
  carries the rest of the committed window as its horizon (``released: false``);
- a robot observed short of its base's end (it ran late, or it is still driving) keeps
  going there: the step holds it to that move (the planner plans the others around it),
  and its update releases nothing new;
- a robot found off its order (somewhere else, or its base's end blocked by a map edit or
  taken by another robot) gets a new order from where it stands (the order's number + 1,
  ``orderUpdateId`` 0); the dispatcher cancels the running one first (``cancelOrder``).

A following session (``follow``, :mod:`.session_execution`) releases by dependencies
instead: each update begins at the base's last node and carries a node per staged action
after it; the base takes every next staged action whose move no robot is before in its
cell's order (:meth:`.execution.DependencyExecutor.dependencies`), so a base grows, step
by step, as the robots ahead report (their state messages' ``lastNodeSequenceId``: node
k of a robot's order is where it stands after ``done0 + k`` finished actions). A robot
never gets a node the executor would not let it go to.

Nodes are cell centres in metres (the map frame); in the ``rotation`` model a node's
``theta`` is the robot's heading there, a turn in place being a node of its own; in
``omni`` the orientation is left free. Orders carry no actions: picks and drops are the
dispatcher's.
"""
from __future__ import annotations

import math
from datetime import datetime, timezone
import numpy as np

from ..errors import ObservationConflict
from ..grid import Grid
from ..vda5050 import order
from .models import C, F, MODELS, R, ROTATION, apply

#: the columns of a session's ``base`` (:attr:`.session.FleetSession.base`); every
#: function here takes the session as its first argument
X, Y, H, NODE, ORDER, SINCE = range(6)


def start(session) -> None:
    """Every robot's first order begins where it stands, at step 0."""
    session.base = [[c[0], c[1], h, 0, 0, 0] for c, h in zip(session.cells, session.heads)]
    if session.follow:
        session.done0 = [0] * len(session.ids)


def following_done(session, states) -> dict[str, int]:
    """A following session: each robot's finished actions by its state message (on its
    order: ``done0`` and the nodes it passed; on no order of the session's yet: none
    reported)."""
    index = {rid: i for i, rid in enumerate(session.ids)}
    out = {}
    for st in states:
        i = index.get(st["serialNumber"])
        if i is not None and st["orderId"] == order_id(session, i):
            out[session.ids[i]] = session.done0[i] + int(st["lastNodeSequenceId"]) // 2
    return out


def released_ahead(session, done: np.ndarray) -> np.ndarray:
    """A following session: per robot, the actions its base releases that it has not
    finished (they may be under way: no map edit takes them back)."""
    node = np.asarray([b[NODE] for b in session.base], np.int64)
    return np.maximum(np.asarray(session.done0, np.int64) + node - done, 0)


def following_orders(session, grid: Grid, fg, ex, deps, t: int) -> list[dict]:
    """Step ``t``'s order update per robot of a following session, from the executor
    ``ex`` as staged (on ``fg``'s vertices) and the staged moves' ``deps``: the stitching
    node, then a node per staged action after the base, released while no move waits."""
    model = MODELS[session.model]
    vda = session.vda
    stamp = datetime.now(timezone.utc)
    deviation = max(vda.get("allowedDeviationXY") or 0.0, grid.resolution / 2)
    out = []
    for i, rid in enumerate(session.ids):
        b = session.base[i]
        path = ex.path(i)                   # (vertex, heading) now and after each action
        r = int(session.done0[i] + b[NODE] - ex.done[i])    # released, not yet finished
        waits = min([k for k, _, _ in deps[i]] + [int(ex.count[i])])
        states = [(fg.vertex_of(b[X], b[Y]), b[H])] + path[r + 1:]
        poses = []
        for v, h in states:
            xy = fg.xy(np.array([v]))
            wx, wy = fg.world(xy)[0]
            poses.append({"x": float(wx), "y": float(wy),
                          "theta": theta_of(grid, h) if model == ROTATION else None})
        released = max(0, waits - r)
        out.append({"robot": rid, "order": order(
            poses, manufacturer=vda["manufacturer"], serial_number=rid,
            order_id=order_id(session, i), map_id=vda.get("mapId") or session.map_ref,
            order_update_id=t - b[SINCE], header_id=_header_id(session, i, t),
            version=vda["version"], allowed_deviation_xy=deviation, released=released,
            timestamp=stamp, first_node=b[NODE])})
        if released:
            v, h = states[released]
            (x, y), = fg.xy(np.array([v])).tolist()
            session.base[i] = [x, y, h if model == ROTATION else b[H], b[NODE] + released,
                               b[ORDER], b[SINCE]]
    return out


def order_id(session, i: int) -> str:
    return f"{session.id}-{session.ids[i]}-{session.base[i][ORDER]}"


def theta_of(grid: Grid, heading: int) -> float:
    """The map-frame angle (radians, in (-pi, pi]) of a heading (0 east, 1 south, ...)."""
    a = grid.yaw - heading * math.pi / 2
    return math.atan2(math.sin(a), math.cos(a))


def observed(session, i: int | None, state: dict) -> dict:
    """Robot ``i``'s observed state (``{"id", "cell" | "pose", "heading"?}``; ``i`` None:
    not a robot of the session) from its VDA 5050 ``state`` message: its last node when
    that is its order's base end or the node before (the order's own record of where that
    is), else its ``agvPosition``; neither: just its id."""
    rid = state["serialNumber"]
    if session.base is not None and i is not None and state["orderId"] == order_id(session, i):
        b = session.base[i]
        if state["lastNodeSequenceId"] == 2 * b[NODE]:
            return {"id": rid, "cell": {"x": b[X], "y": b[Y]}, "heading": b[H]}
        if state["lastNodeSequenceId"] == 2 * b[NODE] - 2 and _moved(session, i):
            x, y = session.cells[i]
            return {"id": rid, "cell": {"x": x, "y": y}, "heading": session.heads[i]}
    p = state.get("agvPosition")
    if p is not None and p["positionInitialized"]:
        return {"id": rid, "pose": {"x": p["x"], "y": p["y"], "theta": p["theta"]}}
    return {"id": rid}


def observations(session, index: dict[str, int], states) -> list[dict]:
    """Every robot's observed state from its state message (:func:`observed`; ``index``:
    robot id -> its index); OBSERVATION_CONFLICT names the robots that give no position."""
    seen = [observed(session, index.get(st["serialNumber"]), st) for st in states]
    lost = [o["id"] for o in seen if "cell" not in o and "pose" not in o][:20]
    if lost:
        raise ObservationConflict(
            f"robot(s) {', '.join(lost)} report neither a node of their order nor an "
            "initialised agvPosition", {"robots": lost, "reason": "no_position"})
    return seen


def _moved(session, i: int) -> bool:
    """Robot i's base end is not where it was last observed (its last step released a
    move)."""
    b, (x, y), h = session.base[i], session.cells[i], session.heads[i]
    return (b[X], b[Y]) != (x, y) or (session.model == "rotation" and b[H] != h)


def held(session, planner, vertex: np.ndarray, at: np.ndarray,
         hd: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Per robot the action it is held to (-1: none), and the robots that get a new order.
    ``planner``: the session's :class:`~planner_core.fleet.lifelong.LifelongPlanner`;
    ``vertex``, ``at``, ``hd``: the observed robots' vertices, cells and headings."""
    n = len(session.ids)
    fixed = np.full(n, -1, np.int64)
    renew = []
    rotation = session.model == "rotation"
    base = np.asarray(session.base, np.int64).reshape(n, 6)
    target = planner.vertices(base[:, [X, Y]])
    on_end = (base[:, X] == at[:, 0]) & (base[:, Y] == at[:, 1])
    if rotation:
        on_end &= base[:, H] == hd
    taken = np.zeros(planner.fg.nbrs.shape[0] + 1, bool)
    taken[vertex] = True
    nbrs = planner.fg.nbrs
    for i in np.flatnonzero(~on_end).tolist():
        v, h, u, want = int(vertex[i]), int(hd[i]), int(target[i]), int(base[i, H])
        a = -1
        if _moved(session, i) and (at[i].tolist() == session.cells[i]) and \
                (not rotation or h == session.heads[i]) and u >= 0:
            if u == v:                       # a turn in place (rotation only)
                a = {1: R, 3: C}.get((want - h) % 4, -1)
            elif not taken[u]:
                d = [int(w) for w in nbrs[v]].index(u) if u in nbrs[v] else -1
                a = d if not rotation else (F if d == h == want else -1)
        if a >= 0:
            fixed[i] = a
        else:
            renew.append(i)
    return fixed, renew


#: headerIds a session takes per robot at a time (a day at 1 step a second)
HEADER_BLOCK = 100_000


def headers_due(session, t: int) -> bool:
    """Step ``t`` needs a new block of header ids (:func:`take_headers`)."""
    h = session.headers
    return session.vda is not None and (h is None or t - h["from"] >= HEADER_BLOCK)


def take_headers(session, t: int, firsts: list[int]) -> None:
    """From step ``t`` on, robot i's headerIds are ``firsts[i]``, ``firsts[i] + 1``, ...
    (a block of :data:`HEADER_BLOCK` taken from its header counter)."""
    session.headers = {"from": t, "first": [int(f) for f in firsts]}


def _header_id(session, i: int, t: int) -> int:
    h = session.headers
    return t if h is None else h["first"][i] + t - h["from"]


def step_orders(session, grid: Grid, planner, window: np.ndarray,
                at: np.ndarray, hd: np.ndarray, renew: list[int], t: int) -> list[dict]:
    """Step ``t``'s order message per robot from its committed ``window`` (``(k, n)``
    action ids, the first what it does now, from the observed cells ``at`` and headings
    ``hd``), each robot's base moved on to where its first action takes it."""
    n = len(session.ids)
    model = MODELS[session.model]
    for i in renew:
        session.base[i] = [int(at[i, 0]), int(at[i, 1]), int(hd[i]), 0,
                           session.base[i][ORDER] + 1, t]
    pos, head = planner.vertices(at), np.asarray(hd, np.int64)
    steps = []                                   # vertex and heading per action, per robot
    for k in range(window.shape[0]):
        pos, head = apply(model, planner.fg.nbrs, pos, head, window[k])
        steps.append((pos, head if model == ROTATION else np.zeros(n, np.int64)))
    base = np.asarray(session.base, np.int64).reshape(n, 6)
    ends = planner.vertices(base[:, [X, Y]])
    used = np.unique(np.concatenate([ends] + [p for p, _ in steps]))
    xy = planner.fg.xy(used)
    metres = planner.fg.world(xy)
    world = dict(zip(used.tolist(), zip(metres[:, 0].tolist(), metres[:, 1].tolist(),
                                        xy[:, 0].tolist(), xy[:, 1].tolist())))
    steps = [(p.tolist(), h.tolist()) for p, h in steps]
    ends = ends.tolist()
    vda = session.vda
    stamp = datetime.now(timezone.utc)
    deviation = max(vda.get("allowedDeviationXY") or 0.0, grid.resolution / 2)
    out = []
    for i in range(n):
        b = session.base[i]
        prev = (ends[i], b[H] if model == ROTATION else 0)
        nodes, released = [prev], 0
        for k, (p, h) in enumerate(steps):
            st = (p[i], h[i])
            if st != prev:
                nodes.append(st)
                released = released or int(k == 0)
                prev = st
        poses = []
        for v, h in nodes:
            wx, wy, _, _ = world[v]
            poses.append({"x": wx, "y": wy,
                          "theta": theta_of(grid, h) if model == ROTATION else None})
        out.append({"robot": session.ids[i], "order": order(
            poses, manufacturer=vda["manufacturer"], serial_number=session.ids[i],
            order_id=order_id(session, i), map_id=vda.get("mapId") or session.map_ref,
            order_update_id=t - b[SINCE], header_id=_header_id(session, i, t),
            version=vda["version"],
            allowed_deviation_xy=deviation, released=released, timestamp=stamp,
            first_node=b[NODE])})
        if released:
            v, h = nodes[1]
            _, _, x, y = world[v]
            session.base[i] = [x, y, h if model == ROTATION else int(hd[i]),
                               b[NODE] + 1, b[ORDER], b[SINCE]]
    return out
