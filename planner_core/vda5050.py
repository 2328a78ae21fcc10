"""VDA 5050 order messages (the interface between fleet control and AGVs/AMRs, versions
2.0.0 and 2.1.0) from planned poses.

Nodes are the path's waypoints (``nodePosition`` in metres and radians, map frame; even
``sequenceId``s from 0), edges join consecutive nodes (odd ``sequenceId``s, ``length`` in
metres); nodes carry the actions a request names for them (pick at the start, drop at the
goal, ...), edges none. Nodes up to ``released`` are the base (``released: true``), the
rest the horizon, which :func:`order_update` releases when the robots they wait for have
passed (the fleet planner's dependencies, as ``hold`` lists).
"""
from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any


def order(poses: list[dict], *, manufacturer: str, serial_number: str, order_id: str,
          map_id: str, order_update_id: int = 0, header_id: int = 0,
          version: str = "2.0.0", allowed_deviation_xy: float = 0.0,
          released: int | None = None, timestamp: datetime | None = None,
          actions: dict[int, list[dict]] | None = None, first_node: int = 0
          ) -> dict[str, Any]:
    """An order through ``poses`` (``[{"x", "y", "theta"}]``; a theta of None leaves the
    node's orientation free); ``released``: the index of the last base node (default:
    all); ``actions``: node index (negative from the end) -> VDA 5050 actions
    (``actionType``, ``blockingType``, ...; an ``actionId`` is made when missing).
    ``first_node``: the number of the first node of the order (an order update goes on
    from its stitching node: ``sequenceId`` ``2 * first_node``, id ``{orderId}-n{k}``)."""
    last = len(poses) - 1 if released is None else released
    at = {k % len(poses): v for k, v in (actions or {}).items()}
    nodes = []
    for k, p in enumerate(poses):
        n = first_node + k
        place = {"x": p["x"], "y": p["y"], "theta": p["theta"], "mapId": map_id,
                 "allowedDeviationXY": allowed_deviation_xy}
        if p["theta"] is None:
            del place["theta"]
        nodes.append({
            "nodeId": f"{order_id}-n{n}", "sequenceId": 2 * n, "released": k <= last,
            "actions": [{**a, "actionId": a.get("actionId") or f"{order_id}-n{n}-a{j}"}
                        for j, a in enumerate(at.get(k, ()))],
            "nodePosition": place})
    edges = []
    for k in range(len(poses) - 1):
        a, b = poses[k], poses[k + 1]
        n = first_node + k
        edges.append({
            "edgeId": f"{order_id}-e{n}", "sequenceId": 2 * n + 1, "released": k + 1 <= last,
            "startNodeId": nodes[k]["nodeId"], "endNodeId": nodes[k + 1]["nodeId"],
            "actions": [], "length": math.hypot(b["x"] - a["x"], b["y"] - a["y"])})
    stamp = (timestamp or datetime.now(timezone.utc)).isoformat(timespec="milliseconds")
    return {"headerId": header_id, "timestamp": stamp.replace("+00:00", "Z"),
            "version": version, "manufacturer": manufacturer, "serialNumber": serial_number,
            "orderId": order_id, "orderUpdateId": order_update_id, "nodes": nodes,
            "edges": edges}


def released_through(hold: list[dict], progress: dict[str, int], base_end: int,
                     nodes: list[int]) -> int:
    """The sequence id of the last node that may be released: past ``base_end`` (the
    current base's last node) up to the first of the order's ``nodes`` (their sequence
    ids, in order) whose ``hold`` is not met yet. ``hold``: ``[{"nodeSequenceId", "until":
    [{"serialNumber", "nodeSequenceId"}]}]`` (the fleet answer's); ``progress``: each
    robot's ``lastNodeSequenceId`` (its VDA 5050 state)."""
    waits = {h["nodeSequenceId"]: h["until"] for h in hold}
    end = base_end
    for seq in nodes:
        if seq <= base_end:
            continue
        if any(progress.get(u["serialNumber"], -1) < u["nodeSequenceId"]
               for u in waits.get(seq, ())):
            break
        end = seq
    return end


def order_update(previous: dict[str, Any], released_to: int, *, header_id: int,
                 timestamp: datetime | None = None) -> dict[str, Any] | None:
    """The order update that extends ``previous``'s base to the node of sequence id
    ``released_to``: the same ``orderId``, ``orderUpdateId`` + 1, and, as VDA 5050 asks,
    the nodes and edges from the previous base's last node on (the stitching node first),
    released up to ``released_to``. None when that releases nothing new."""
    nodes, edges = previous["nodes"], previous["edges"]
    base_end = max((n["sequenceId"] for n in nodes if n["released"]), default=0)
    if released_to <= base_end:
        return None
    keep_nodes = [{**n, "released": n["sequenceId"] <= released_to}
                  for n in nodes if n["sequenceId"] >= base_end]
    keep_edges = [{**e, "released": e["sequenceId"] < released_to}
                  for e in edges if e["sequenceId"] > base_end]
    stamp = (timestamp or datetime.now(timezone.utc)).isoformat(timespec="milliseconds")
    return {**previous, "headerId": header_id, "timestamp": stamp.replace("+00:00", "Z"),
            "orderUpdateId": previous["orderUpdateId"] + 1, "nodes": keep_nodes,
            "edges": keep_edges}
