"""VDA 5050 order messages (the interface between fleet control and AGVs/AMRs, versions
2.0.0 and 2.1.0) from planned poses.

Nodes are the path's waypoints (``nodePosition`` in metres and radians, map frame; even
``sequenceId``s from 0), edges join consecutive nodes (odd ``sequenceId``s, ``length`` in
metres); every action list is empty. Nodes up to ``released`` are the base
(``released: true``), the rest the horizon, which the fleet control releases with an
order update when the robots they wait for have passed (see the fleet planner's
dependencies).
"""
from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any

VERSIONS = ("2.0.0", "2.1.0")


def order(poses: list[dict], *, manufacturer: str, serial_number: str, order_id: str,
          map_id: str, order_update_id: int = 0, header_id: int = 0,
          version: str = "2.0.0", allowed_deviation_xy: float = 0.0,
          released: int | None = None, timestamp: datetime | None = None) -> dict[str, Any]:
    """An order through ``poses`` (``[{"x", "y", "theta"}]``); ``released``: the index of
    the last base node (default: all)."""
    last = len(poses) - 1 if released is None else released
    nodes = []
    for k, p in enumerate(poses):
        nodes.append({
            "nodeId": f"{order_id}-n{k}", "sequenceId": 2 * k, "released": k <= last,
            "actions": [],
            "nodePosition": {"x": p["x"], "y": p["y"], "theta": p["theta"], "mapId": map_id,
                             "allowedDeviationXY": allowed_deviation_xy}})
    edges = []
    for k in range(len(poses) - 1):
        a, b = poses[k], poses[k + 1]
        edges.append({
            "edgeId": f"{order_id}-e{k}", "sequenceId": 2 * k + 1, "released": k + 1 <= last,
            "startNodeId": nodes[k]["nodeId"], "endNodeId": nodes[k + 1]["nodeId"],
            "actions": [], "length": math.hypot(b["x"] - a["x"], b["y"] - a["y"])})
    stamp = (timestamp or datetime.now(timezone.utc)).isoformat(timespec="milliseconds")
    return {"headerId": header_id, "timestamp": stamp.replace("+00:00", "Z"),
            "version": version, "manufacturer": manufacturer, "serialNumber": serial_number,
            "orderId": order_id, "orderUpdateId": order_update_id, "nodes": nodes,
            "edges": edges}
