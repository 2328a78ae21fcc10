"""Named maps with versions, live edits and keep-out zones (the local store); the shared
store is tested with a real Redis in tests/system/test_shared_store.py."""
import numpy as np
import pytest

from tests.helpers.api import assert_error, client, rows_png
from tests.helpers.oracle import distances

ROWS = ["..........", "..........", ".........."]
MAP = {"format": "rows", "rows": ROWS, "resolution": 0.5}
Q = {"start": {"x": 0, "y": 1}, "goal": {"x": 9, "y": 1}, "algorithm": "astar"}


def length(c, map_id):
    r = c.post("/v1/plan", json={"map_id": map_id, **Q})
    assert r.status_code == 200, r.text
    return r.json()["metrics"]["length"], r.json()["map_version"]


def test_put_patch_and_plan_by_name_and_version(c):
    r = c.put("/v1/maps/bay", json={"map": MAP})
    assert r.status_code == 200 and r.json()["version"] == 1
    assert length(c, "bay") == (9.0, "bay@1")
    wall = [{"op": "block", "rect": {"x0": 5, "y0": 0, "x1": 5, "y1": 1}}]
    r = c.patch("/v1/maps/bay", json={"operations": wall})
    assert r.status_code == 200 and r.json()["version"] == 2 and r.json()["kind"] == "patch"
    assert r.json()["blocked_cells"] == 2
    got, version = length(c, "bay")
    blocked = np.zeros((3, 10), bool)
    blocked[0:2, 5] = True
    assert version == "bay@2" and got == pytest.approx(distances(blocked, (0, 1))[1, 9])
    assert length(c, "bay@1") == (9.0, "bay@1")             # versions are immutable
    r = c.patch("/v1/maps/bay", json={"operations": wall, "if_version": 1})
    assert_error(r, 409, "MAP_VERSION_CONFLICT")
    assert r.json()["error"]["details"]["version"] == 2
    assert_error(c.put("/v1/maps/bay", json={"map": MAP, "if_version": 0}), 409,
                 "MAP_VERSION_CONFLICT")
    versions = c.get("/v1/maps/bay/versions").json()["versions"]
    assert [v["version"] for v in versions] == [1, 2]
    assert versions[1]["map_id"] == "bay@2"
    info = c.get("/v1/maps/bay").json()
    assert info["version"] == info["latest_version"] == 2 and info["map_id"] == "bay"
    assert c.get("/v1/maps/bay@1").json()["map_id"] == "bay@1"
    assert c.get("/v1/maps/bay/image").content[:4] == b"\x89PNG"


def test_every_answer_names_the_version(c):
    c.put("/v1/maps/bay", json={"map": MAP})
    pts = {"start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 2}}
    for path, body in [("/v1/compare", {**pts, "algorithms": ["astar"]}),
                       ("/v1/plan/batch", {"queries": [pts]}),
                       ("/v1/costs", {"sources": [pts["start"]], "targets": [pts["goal"]]})]:
        r = c.post(path, json={"map_id": "bay", **body})
        assert r.json()["map_version"] == "bay@1", path


def test_edits_in_metres_and_every_shape(c):
    c.put("/v1/maps/hall", json={"map": {"format": "rows", "rows": ["." * 20] * 10,
                                         "resolution": 0.5, "origin": {"x": 10, "y": 20}}})
    r = c.patch("/v1/maps/hall", json={"frame": "map", "operations": [
        {"op": "block", "circle": {"x": 15.25, "y": 22.75, "r": 0.6}},
        {"op": "unknown", "polygon": [[10.0, 20.0], [12.0, 20.0], [10.0, 22.0]]},
        {"op": "cost", "value": 4, "rect": {"x0": 18, "y0": 20, "x1": 19.9, "y1": 24.9}}]})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["blocked_cells"] == 5 and body["unknown_cells"] > 0 and body["cost_layer"]
    assert_error(c.patch("/v1/maps/hall", json={"operations": [
        {"op": "cost", "rect": {"x0": 0, "y0": 0, "x1": 1, "y1": 1}}]}), 422,
        "INVALID_REQUEST")
    assert_error(c.patch("/v1/maps/nope", json={"operations": [
        {"op": "block", "rect": {"x0": 0, "y0": 0, "x1": 1, "y1": 1}}]}), 404, "UNKNOWN_MAP")


def test_zones_stay_across_uploads_until_removed(c):
    c.put("/v1/maps/bay", json={"map": MAP})
    r = c.put("/v1/maps/bay/zones/charging", json={"op": "block",
                                                   "rect": {"x0": 4, "y0": 0, "x1": 5, "y1": 2}})
    assert r.status_code == 200 and r.json()["zones"] == ["charging"]
    assert_error(c.post("/v1/plan", json={"map_id": "bay", **Q}), 422, "NO_VALID_PATH")
    # a new upload keeps the zone on top
    r = c.put("/v1/maps/bay", json={"map": MAP})
    assert r.json()["zones"] == ["charging"] and r.json()["blocked_cells"] == 6
    # an edit under a zone: the zone still wins
    c.patch("/v1/maps/bay", json={"operations": [
        {"op": "clear", "rect": {"x0": 0, "y0": 0, "x1": 9, "y1": 2}}]})
    assert c.get("/v1/maps/bay").json()["blocked_cells"] == 6
    assert c.get("/v1/maps/bay/zones/charging").json()["rect"]["x0"] == 4
    r = c.delete("/v1/maps/bay/zones/charging")
    assert r.status_code == 200 and r.json()["zones"] == [] and r.json()["blocked_cells"] == 0
    assert length(c, "bay")[0] == 9.0
    assert_error(c.delete("/v1/maps/bay/zones/charging"), 404, "UNKNOWN_MAP")
    assert_error(c.put("/v1/maps/bay/zones/x", json={"op": "clear", "rect": {
        "x0": 0, "y0": 0, "x1": 1, "y1": 1}}), 422, "INVALID_REQUEST")


def test_names_list_once_and_old_versions_are_pruned(tmp_path):
    with client(tmp_path, map_versions_kept=3) as c:
        for k in range(6):
            c.post("/v1/maps", json={"map": {"format": "rows",
                                             "rows": ["." * (5 + k)] * 3}, "name": "warehouse"})
        maps = [m for m in c.get("/v1/maps").json()["maps"] if m.get("name") == "warehouse"
                and not m["map_id"].startswith("m")]
        assert len(maps) == 1 and maps[0]["version"] == 6
        assert [v["version"] for v in c.get("/v1/maps/warehouse/versions").json()["versions"]] \
            == [4, 5, 6]
        assert_error(c.post("/v1/plan", json={"map_id": "warehouse@2", **Q}), 404,
                     "UNKNOWN_MAP")


def test_upload_as_a_version_and_names_are_checked(c):
    files = {"map": ("m.png", rows_png(ROWS))}
    r = c.put("/v1/maps/dock/upload", files=files, data={"resolution": "0.1"})
    assert r.status_code == 200 and r.json()["resolution"] == 0.1
    assert_error(c.put("/v1/maps/paper-maze-60", json={"map": MAP}), 409, "READ_ONLY_MAP")
    assert_error(c.put("/v1/maps/bad name!", json={"map": MAP}), 404, "UNKNOWN_MAP")
    assert_error(c.delete("/v1/maps/dock@1"), 409, "READ_ONLY_MAP")
    assert c.delete("/v1/maps/dock").status_code == 204
    assert_error(c.get("/v1/maps/dock"), 404, "UNKNOWN_MAP")


def test_edit_writes_need_the_key(tmp_path):
    with client(tmp_path, api_key="k") as c:
        assert_error(c.put("/v1/maps/bay", json={"map": MAP}), 401, "UNAUTHORIZED")
        assert c.put("/v1/maps/bay", json={"map": MAP}, headers={"X-API-Key": "k"}).status_code == 200
        assert_error(c.patch("/v1/maps/bay", json={"operations": [
            {"op": "block", "rect": {"x0": 0, "y0": 0, "x1": 0, "y1": 0}}]}), 401, "UNAUTHORIZED")


def test_deleting_an_anonymous_map_a_version_uses_is_refused(c):
    mid = c.post("/v1/maps", json={"map": MAP, "name": "bay"}).json()["map_id"]
    r = c.delete(f"/v1/maps/{mid}")
    assert_error(r, 409, "READ_ONLY_MAP")
    assert r.json()["error"]["details"]["used_by"] == ["bay@1"]
    assert c.get("/v1/maps/bay").json()["content_id"] == mid
    assert length(c, "bay")[1] == "bay@1"
    assert c.delete("/v1/maps/bay").status_code == 204
    assert c.delete(f"/v1/maps/{mid}").status_code == 204
    assert_error(c.get(f"/v1/maps/{mid}"), 404, "UNKNOWN_MAP")
