"""Work that multiplies is bounded before it starts: a fleet's cell size and robot radius
by the map, an answer that cannot fit refused before solving, masks counted in the answer,
a thin map by its padded size, a PGM header by its length, an edit by its cell tests."""
import io
import time

import numpy as np
from PIL import Image

from tests.helpers.api import assert_error, client

MAP = {"format": "rows", "rows": ["." * 40] * 40, "resolution": 0.05}
ROBOT = {"id": "a", "start": {"x": 0, "y": 0}, "goal": {"x": 39, "y": 39}}


def fleet(c, **options):
    return c.post("/v1/fleet/plan", json={"map": MAP, "robots": [ROBOT],
                                          "options": {"time_limit_ms": 2000, **options}})


def test_a_fleets_cell_size_and_radius_are_bounded_by_the_map(tmp_path):
    with client(tmp_path) as c:
        assert fleet(c).status_code == 200        # the fleet kernels compiled: time the rest
        for options in ({"cell_size_m": 32000}, {"cell_size_m": 1e15}, {"cell_size_m": 2.1},
                        {"robot_radius_m": 6000}, {"robot_radius_m": 2.1}):
            t = time.perf_counter()
            e = assert_error(fleet(c, **options), 422, "INVALID_REQUEST")
            assert time.perf_counter() - t < 5 and e["details"]["max"] == 2.0, (options, e)
        assert fleet(c, cell_size_m=0.5).status_code == 200
        assert fleet(c, robot_radius_m=0.05).status_code == 200


def test_a_fleet_whose_answer_cannot_fit_is_refused_before_solving(tmp_path):
    rows = ["." * 200] * 200
    robots = [{"id": f"r{k}", "start": {"x": k, "y": 0}, "goal": {"x": 199 - k, "y": 199}}
              for k in range(60)]
    with client(tmp_path, max_answer_points=20000) as c:
        assert fleet(c).status_code == 200        # the fleet kernels compiled: time the rest
        t = time.perf_counter()
        r = c.post("/v1/fleet/plan", json={"map": {"format": "rows", "rows": rows},
                                            "robots": robots, "options": {"time_limit_ms": 20000}})
        e = assert_error(r, 422, "ANSWER_TOO_LARGE")
        assert time.perf_counter() - t < 5 and e["details"]["least_points"] > 20000
        assert "include_paths" in e["message"]
        r = c.post("/v1/fleet/plan", json={"map": {"format": "rows", "rows": rows},
                                            "robots": robots, "include_paths": False,
                                            "options": {"time_limit_ms": 20000}})
        assert r.status_code == 200, r.text[:300]


def test_the_waypoints_that_corners_and_turns_add_are_counted_before_solving(tmp_path):
    rows = ["." * 200] * 200
    robots = [{"id": f"r{k}", "start": {"x": k % 100, "y": k // 100},
               "goal": {"x": 199 - k % 100, "y": 199 - k // 100}, "heading": 2}
              for k in range(400)]                   # each must turn and has a corner
    with client(tmp_path, max_answer_points=1000) as c:
        r = c.post("/v1/fleet/plan", json={"map": {"format": "rows", "rows": rows},
                                            "robots": robots, "include_paths": False,
                                            "options": {"time_limit_ms": 20000,
                                                        "model": "rotation"}})
        e = assert_error(r, 422, "ANSWER_TOO_LARGE")
        # least_points: refused by the check before solving (after it, the answer's
        # budget would say how many points it had counted instead)
        assert e["details"]["least_points"] >= 400 * 3 and "points" not in e["details"]
        assert "compress_path" not in e["message"] and "fewer robots" in e["message"]


def test_expanded_masks_count_against_the_answer(tmp_path):
    rows = ["." * 300] * 300
    body = {"map": {"format": "rows", "rows": rows}, "start": {"x": 0, "y": 0},
            "goal": {"x": 299, "y": 299}, "include_expanded": True,
            "algorithms": ["dijkstra"] * 8, "compress_path": True}
    with client(tmp_path, max_answer_points=2000) as c:
        e = assert_error(c.post("/v1/compare", json=body), 422, "ANSWER_TOO_LARGE")
        assert e["details"]["points"] > 2000                   # 90000 cells: 500 points a mask
        assert c.post("/v1/compare", json={**body, "algorithms": ["dijkstra"]}).status_code == 200
        assert c.post("/v1/compare", json={**body, "include_expanded": False}).status_code == 200


def png(a):
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()


def test_thin_maps_and_long_pgm_headers_are_refused_at_once(tmp_path):
    with client(tmp_path, max_cells=1 << 20) as c:
        e = assert_error(c.post("/v1/maps/upload", files={
            "map": ("s.png", png(np.full((1, 1 << 20), 255, np.uint8)))}), 413, "MAP_TOO_LARGE")
        assert e["details"]["padded_cells"] > e["details"]["max_padded_cells"]
        assert c.post("/v1/maps/upload", files={
            "map": ("s.png", png(np.full((1024, 1024), 255, np.uint8)))}).status_code == 201
        pgm = b"P5\n#" + b"x" * (8 << 20) + b"\n2 2\n255\n" + bytes([255] * 4)
        t = time.perf_counter()
        assert_error(c.post("/v1/maps/upload", files={"map": ("m.pgm", pgm)}), 422,
                     "INVALID_MAP")
        assert time.perf_counter() - t < 3


def test_an_edit_past_its_cell_tests_is_refused_before_the_work(tmp_path):
    big = {"format": "rows", "rows": ["." * 2048] * 2048}
    with client(tmp_path) as c:
        assert c.put("/v1/maps/bay", json={"map": big}).status_code == 200
        poly = [[1000 + 1000 * np.cos(a), 1000 + 1000 * np.sin(a)]
                for a in np.linspace(0, 6.28, 1000, endpoint=False)]
        ops = [{"op": "block", "polygon": poly}] * 20
        t = time.perf_counter()
        e = assert_error(c.patch("/v1/maps/bay", json={"operations": ops}), 422,
                         "INVALID_REQUEST")
        assert time.perf_counter() - t < 5 and e["details"]["work"] > e["details"]["max_work"]
        assert [v["version"] for v in c.get("/v1/maps/bay/versions").json()["versions"]] == [1]
