"""Numbers that broke the service before, at every endpoint that takes points, edits or a
frame: NaN, Infinity, 1e400, 1e308 metres, integers of hundreds of digits. Each is a 4xx
error body naming what is wrong, never a 500."""
import pytest

from tests.helpers.api import ROWS, client

BAD = ["NaN", "Infinity", "-Infinity", "1e400", "1e308", "-1e308", "9" * 401, "1" + "0" * 20]
MAP = '{"format": "rows", "rows": %s, "resolution": 0.5}' % str(ROWS).replace("'", '"')


def bodies(v: str):
    p = '{"x": %s, "y": 1}' % v
    q = '{"x": 1, "y": 1}'
    for frame in ("cell", "map"):
        yield "/v1/plan", '{"map": %s, "start": %s, "goal": %s, "frame": "%s"}' % (MAP, p, q, frame)
        yield "/v1/compare", '{"map": %s, "start": %s, "goal": %s, "frame": "%s"}' % (MAP, q, p, frame)
        yield "/v1/plan/batch", '{"map": %s, "queries": [{"start": %s, "goal": %s}], "frame": "%s"}' % (MAP, p, q, frame)
        yield "/v1/costs", '{"map": %s, "sources": [%s], "targets": [%s], "frame": "%s"}' % (MAP, p, q, frame)
        yield "/v1/fleet/plan", '{"map": %s, "robots": [{"id": "a", "start": %s, "goal": %s}], "frame": "%s"}' % (MAP, p, q, frame)
        yield "/v1/fleet/assign", '{"map": %s, "robots": [{"id": "a", "start": %s}], "tasks": [{"id": "t", "goal": %s}], "frame": "%s"}' % (MAP, p, q, frame)
    yield "/v1/plan", '{"map": %s, "start": %s, "goal": {"x": 1, "y": 1, "theta": %s}}' % (MAP, q, v)
    yield "/v1/plan", '{"map": {"format": "rows", "rows": ["..", ".."], "resolution": %s}, "start": %s, "goal": %s}' % (v, q, q)
    yield "/v1/plan", '{"map": {"format": "rows", "rows": ["..", ".."], "origin": {"x": %s, "y": 0}}, "start": %s, "goal": %s}' % (v, q, q)
    yield "/v1/plan", '{"map": %s, "start": %s, "goal": %s, "options": {"timeout_ms": %s}}' % (MAP, q, q, v)
    yield "/v1/fleet/plan", '{"map": %s, "robots": [{"id": "a", "start": %s, "goal": %s}], "options": {"cell_size_m": %s}}' % (MAP, q, q, v)
    yield "/v1/fleet/plan", '{"map": %s, "robots": [{"id": "a", "start": %s, "goal": %s}], "options": {"robot_radius_m": %s}}' % (MAP, q, q, v)


def vda_state(v: str, k: int) -> str:
    """A VDA 5050 state message of robot ``a`` with ``v`` as its k-th number."""
    n = ["1", "1", "0.75", "1.75", "0", "80"]      # (1, 1): a's cell
    n[k] = v
    return ('{"headerId": %s, "timestamp": "t", "version": "2.0.0", "manufacturer": "m", '
            '"serialNumber": "a", "orderId": "", "orderUpdateId": 0, "lastNodeId": "", '
            '"lastNodeSequenceId": %s, "nodeStates": [], "edgeStates": [], "driving": false, '
            '"agvPosition": {"x": %s, "y": %s, "theta": %s, "mapId": "bay", '
            '"positionInitialized": true}, "actionStates": [], "batteryState": '
            '{"batteryCharge": %s, "charging": false}, "operatingMode": "AUTOMATIC", '
            '"errors": [], "safetyState": {"eStop": "NONE", "fieldViolation": false}}') % tuple(n)


@pytest.mark.parametrize("v", BAD)
def test_hostile_numbers_are_refused_not_crashed_on(tmp_path, v):
    with client(tmp_path) as c:
        for path, body in bodies(v):
            r = c.post(path, content=body, headers={"Content-Type": "application/json"})
            assert 400 <= r.status_code < 500 or (r.status_code == 200 and path == "/v1/plan/batch"), \
                (path, body[:200], r.status_code, r.text[:300])
            if r.status_code >= 400:
                assert set(r.json()) == {"error"}
            else:                        # a batch answers each query: this one's error
                assert r.json()["results"][0]["status"] == "error"
        c.put("/v1/maps/bay", json={"map": {"format": "rows", "rows": ROWS, "resolution": 0.5}})
        for shape in ({"circle": {"x": 1, "y": 1, "r": v}}, {"circle": {"x": v, "y": 1, "r": 1}},
                      {"rect": {"x0": v, "y0": 0, "x1": 1, "y1": 1}},
                      {"polygon": [[v, 0], [1, 1], [0, 1]]}):
            for frame in ("cell", "map"):
                body = '{"operations": [%s], "frame": "%s"}' % (
                    str({"op": "block", **shape}).replace("'", '"').replace('"%s"' % v, v), frame)
                r = c.patch("/v1/maps/bay", content=body, headers={"Content-Type": "application/json"})
                assert r.status_code in (200, 422), (body, r.status_code, r.text[:300])
        for form in ({"start": f"{v},1", "goal": "1,1"}, {"start": "-,-", "goal": "1,1"},
                     {"start": "²,1", "goal": "1,1"}, {"start": "1,1", "goal": "1,1",
                                                       "origin": f"{v},0"}):
            r = c.post("/v1/plan/upload", data=form,
                       files={"map": ("m.map", b"type octile\nheight 2\nwidth 2\nmap\n..\n..\n")})
            assert r.status_code == 422, (form, r.status_code, r.text[:300])
        # fleet sessions: robots' cells and poses, errands' cells, a step's states
        p, q = '{"x": %s, "y": 1}' % v, '{"x": 1, "y": 1}'
        fid = c.post("/v1/fleets", json={"map_id": "bay", "robots": [
            {"id": "a", "cell": {"x": 1, "y": 1}}]}).json()["fleet_id"]
        for path, body in (
                ("/v1/fleets", '{"map_id": "bay", "robots": [{"id": "a", "cell": %s}]}' % p),
                ("/v1/fleets", '{"map_id": "bay", "robots": [{"id": "a", "pose": %s}]}' % p),
                ("/v1/fleets", '{"map_id": "bay", "robots": [{"id": "a", "pose": '
                               '{"x": 0.5, "y": 0.5, "theta": %s}}]}' % v),
                (f"/v1/fleets/{fid}/errands", '{"errands": [{"id": "e", "cells": [%s]}]}' % p),
                (f"/v1/fleets/{fid}/errands", '{"errands": [{"id": "e", "cells": [%s], '
                                              '"priority": %s}]}' % (q, v)),
                (f"/v1/fleets/{fid}/step", '{"step": 0, "robots": [{"id": "a", "cell": %s}]}' % p),
                (f"/v1/fleets/{fid}/step", '{"step": %s, "robots": [{"id": "a", "cell": %s}]}'
                                           % (v, q)),
                (f"/v1/fleets/{fid}/step", '{"step": 0, "budget_ms": %s, "robots": '
                                           '[{"id": "a", "cell": %s}]}' % (v, q)),
                *((f"/v1/fleets/{fid}/step", '{"step": 0, "states": [%s]}' % vda_state(v, k))
                  for k in range(6))):
            r = c.post(path, content=body, headers={"Content-Type": "application/json"})
            if r.status_code == 200 and path.endswith("/errands"):
                assert r.json()["accepted"] == [] and r.json()["refused"], (body, r.text)
                continue
            assert 400 <= r.status_code < 500, (path, body[:200], r.status_code, r.text[:300])
            assert set(r.json()) == {"error"}
