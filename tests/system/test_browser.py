"""The page, end to end in headless Chromium: pick a map, set start and goal with the
mouse, plan, compare, upload, edit and save versions, see errors, work offline."""

import httpx
import numpy as np
import pytest

from planner_core.formats.movingai import rows_to_blocked
from tests.helpers.api import rows_png
from tests.helpers.browser import ARTIFACTS, choose_map, click_cell
# the shared fixtures, found by pytest under these names
from tests.helpers.browser import browser, page, server  # noqa: F401
from tests.helpers.oracle import distances

pytestmark = pytest.mark.browser


def planned(pg, algorithm, start, goal, w, h):
    """Set start and goal with the mouse on a ``w`` x ``h`` map, plan with ``algorithm``,
    and read the length the metrics table shows."""
    click_cell(pg, *start, w, h, tool="start")
    click_cell(pg, *goal, w, h, tool="goal")
    pg.select_option("#algorithm", algorithm)
    pg.click("#plan")
    pg.wait_for_selector(f"#metrics tr[data-algorithm='{algorithm}']")
    return metric(pg, algorithm, "length")


def metric(pg, algorithm, key):
    return float(pg.inner_text(f"#metrics tr[data-algorithm='{algorithm}'] "
                               f"td[data-metric='{key}']"))


def test_plan_on_bundled_map_matches_the_api(page, server):
    choose_map(page, "paper-outdoor-30")
    click_cell(page, 2, 1, 30, 30, tool="start")
    click_cell(page, 26, 28, 30, 30, tool="goal")
    page.select_option("#algorithm", "astar")
    page.click("#plan")
    page.wait_for_selector("#metrics tr[data-algorithm='astar']")
    page.screenshot(path=str(ARTIFACTS / "plan.png"))
    api = httpx.post(server + "/v1/plan", json={
        "map_id": "paper-outdoor-30", "start": {"x": 2, "y": 1}, "goal": {"x": 26, "y": 28},
        "algorithm": "astar", "options": {"connectivity": 8, "corner_cutting": False}}).json()
    m = api["metrics"]
    assert metric(page, "astar", "length") == pytest.approx(m["length"], abs=0.01)
    assert metric(page, "astar", "expanded_nodes") == m["expanded_nodes"]
    assert metric(page, "astar", "turns_ge_45") == m["turns_ge_45"]
    assert metric(page, "astar", "waypoints") == m["waypoints"]
    assert "Found a path" in page.inner_text("#message")


def test_compare_table_highlights_best(page):
    choose_map(page, "paper-maze-60")
    page.click("#compare")
    page.wait_for_selector("#metrics tr[data-algorithm='adaptive_astar']")
    page.screenshot(path=str(ARTIFACTS / "compare.png"))
    rows = page.locator("#metrics tr[data-algorithm]")
    assert rows.count() == 4
    assert page.locator("#metrics td.best").count() >= 6
    # the optimal rows agree on length
    lengths = {a: metric(page, a, "grid_path_length") for a in ("astar", "dijkstra",
                                                                 "bidirectional_astar")}
    assert len(set(lengths.values())) == 1


def test_upload_png_then_plan(page, tmp_path):
    rows = ["..........", "...@@@....", "...@......", "...@..@@..", "......@..."]
    f = tmp_path / "tiny.png"
    f.write_bytes(rows_png(rows))
    page.set_input_files("#map-file", str(f))
    page.wait_for_function("document.getElementById('message').textContent.includes('10×5')")
    want = distances(rows_to_blocked(rows), (0, 0))[4, 9]
    assert planned(page, "dijkstra", (0, 0), (9, 4), 10, 5) == pytest.approx(want, abs=0.01)
    page.screenshot(path=str(ARTIFACTS / "upload.png"))


def test_error_is_shown_in_words(page, server):
    choose_map(page, "paper-maze-60")
    from planner_core.formats import decode_map_bytes
    blocked = decode_map_bytes(httpx.get(server + "/v1/maps/paper-maze-60/image").content).blocked
    y, x = (int(v) for v in np.argwhere(blocked)[len(np.argwhere(blocked)) // 2])
    click_cell(page, x, y, 60, 60, tool="goal")     # a wall cell
    page.click("#plan")
    page.wait_for_function("document.getElementById('message').className === 'error'")
    assert "The goal is inside an obstacle" in page.inner_text("#message")
    page.screenshot(path=str(ARTIFACTS / "error.png"))


def test_draw_obstacles_changes_the_plan(page):
    page.fill("#new-w", "12")
    page.fill("#new-h", "5")
    page.click("#new-grid")
    straight = planned(page, "astar", (0, 4), (11, 4), 12, 5)
    assert straight == pytest.approx(11)
    for y in range(1, 5):                            # a wall with a gap at the top
        click_cell(page, 6, y, 12, 5, tool="draw")
    page.click("#plan")
    page.wait_for_function("document.querySelector(\"#metrics td[data-metric='length']\") && "
                           f"parseFloat(document.querySelector(\"#metrics td[data-metric='length']\").textContent) > {straight + 0.01}")
    assert metric(page, "astar", "length") > straight


def test_downloads_json_and_png(page, tmp_path):
    choose_map(page, "paper-outdoor-30")
    page.click("#plan")
    page.wait_for_selector("#metrics tr[data-algorithm]")
    with page.expect_download() as d:
        page.click("#dl-json")
    path = tmp_path / "plan.json"
    d.value.save_as(path)
    import json
    body = json.loads(path.read_text())
    assert body["status"] == "ok" and body["path"]
    with page.expect_download() as d:
        page.click("#dl-png")
    d.value.save_as(tmp_path / "plan.png")
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_options_an_algorithm_fixes_are_locked(page):
    choose_map(page, "paper-outdoor-30")
    page.select_option("#opt-connectivity", "4")
    page.select_option("#algorithm", "jps")
    assert page.is_disabled("#opt-heuristic") and page.is_disabled("#opt-connectivity")
    assert page.input_value("#opt-connectivity") == "8"
    page.click("#plan")
    page.wait_for_selector("#metrics tr[data-algorithm='jps']")
    page.select_option("#algorithm", "astar")
    assert not page.is_disabled("#opt-heuristic") and not page.is_disabled("#opt-connectivity")


def test_save_a_drawn_map_as_versions(page, server):
    """Draw on a bundled map, save it under a name (version 1, the map as drawn), draw
    again and save (version 2: the edit, sent as operations on version 1), and see the
    version planned on."""
    choose_map(page, "paper-outdoor-30")
    for x in range(5, 9):
        click_cell(page, x, 15, 30, 30, tool="draw")
    page.click("#save-map summary")
    page.fill("#save-name", "drawn-bay")
    page.click("#save")
    page.wait_for_function("document.getElementById('message').textContent.includes('version 1')")
    v1 = httpx.get(server + "/v1/maps/drawn-bay").json()
    base = httpx.get(server + "/v1/maps/paper-outdoor-30").json()
    assert v1["version"] == 1 and v1["resolution"] == base["resolution"]
    click_cell(page, 20, 20, 30, 30, tool="draw")
    click_cell(page, 21, 20, 30, 30)
    page.click("#save")
    page.wait_for_function("document.getElementById('message').textContent.includes('version 2')")
    v2 = httpx.get(server + "/v1/maps/drawn-bay").json()
    assert v2["kind"] == "patch" and v2["blocked_cells"] >= v1["blocked_cells"] + 1
    assert "drawn-bay version 2 of 2" in page.inner_text("#map-version")
    page.select_option("#map-select", "drawn-bay")
    page.wait_for_function("document.getElementById('message').textContent.includes('Set start')")
    page.click("#plan")
    page.wait_for_selector("#metrics tr[data-algorithm]")
    assert page.inner_text("#map-version") == "Planned on drawn-bay@2."
    # someone else saves meanwhile: the page's edit is refused, not lost silently
    httpx.patch(server + "/v1/maps/drawn-bay", json={"operations": [
        {"op": "block", "rect": {"x0": 0, "y0": 0, "x1": 0, "y1": 0}}]})
    click_cell(page, 22, 22, 30, 30, tool="draw")
    page.click("#save")
    page.wait_for_function("document.getElementById('message').className === 'error'")
    assert "Someone saved this map since you loaded it" in page.inner_text("#message")
    page.screenshot(path=str(ARTIFACTS / "versions.png"))


def _requests(browser, server, path, ready_selector):
    """Load ``path`` and wait for ``ready_selector``; return every URL the page asked for
    and, per URL, how it failed (None when it was answered)."""
    pg = browser.new_page()
    asked, failed = [], {}
    pg.on("request", lambda r: asked.append(r.url))
    pg.on("requestfailed", lambda r: failed.__setitem__(r.url, r.failure))
    pg.goto(server + path)
    pg.wait_for_selector(ready_selector, state="attached", timeout=30000)
    pg.screenshot(path=str(ARTIFACTS / f"{path.strip('/') or 'index'}.png"))
    pg.close()
    return asked, failed


@pytest.mark.parametrize("path,ready", [
    ("/docs", ".swagger-ui .opblock-summary-path[data-path='/v1/plan']"),
    ("/redoc", "redoc h1, .redoc-wrap h1"),
    ("/", "#map-select option[value='paper-maze-60']"),
])
def test_pages_work_without_internet(browser, server, path, ready):
    """Swagger UI, ReDoc and the page render from the service's own assets (this machine
    has no internet), and nothing leaves the service: the pages' content security policy
    makes the browser refuse any other address (ReDoc's bundle asks a CDN for a logo)."""
    ARTIFACTS.mkdir(exist_ok=True)
    asked, failed = _requests(browser, server, path, ready)
    outside = [u for u in asked if not u.startswith((server, "data:", f"blob:{server}"))]
    assert all(failed.get(u) == "csp" for u in outside), (outside, failed)
    assert len(asked) - len(outside) >= 2


def test_upload_selects_the_map_with_its_ros_yaml(page, server, tmp_path):
    from planner_core import Grid
    from planner_core.formats.ros_yaml import save_ros_map
    blocked = np.zeros((20, 30), bool)
    blocked[5:15, 12] = True
    pgm, yml = save_ros_map(Grid(blocked, resolution=0.1, origin=(1.0, 2.0), yaw=0.5),
                            tmp_path / "hall")
    page.set_input_files("#map-yaml", str(yml))
    page.set_input_files("#map-file", str(pgm))
    page.wait_for_function("document.getElementById('message').textContent.includes('30×20')")
    selected = page.input_value("#map-select")
    meta = httpx.get(f"{server}/v1/maps/{selected}").json()
    assert meta["width"] == 30 and meta["height"] == 20 and meta["resolution"] == 0.1
    assert meta["origin"]["yaw"] == pytest.approx(0.5)
    assert "30×20" in page.inner_text("#map-status")


def test_layout_at_1024x700_keeps_the_canvas_and_errors_in_view(browser, server):
    """On a small screen the canvas stays in view while the controls scroll, and an error
    shows beside the button that caused it, inside the screen."""
    pg = browser.new_page(viewport={"width": 1024, "height": 700}, bypass_csp=True)
    try:
        pg.goto(server + "/")
        pg.wait_for_function("document.getElementById('map-select').options.length > 1")
        choose_map(pg, "paper-outdoor-30")
        pg.fill("#fleet-n", "60")
        pg.click("#fleet-random")
        pg.select_option("#fleet-algorithm", "cbs")
        pg.fill("#fleet-time", "10")
        pg.click("#fleet-plan")
        pg.wait_for_function("document.getElementById('fleet-status').className.includes('error')")
        status = pg.locator("#fleet-status")
        assert "TIMEOUT" in status.inner_text() or "FLEET_UNSOLVED" in status.inner_text()
        s, b = status.bounding_box(), pg.locator("#fleet-plan").bounding_box()
        assert 0 <= s["y"] and s["y"] + s["height"] <= 700, s
        assert 0 <= s["y"] - (b["y"] + b["height"]) <= 40, (s, b)
        pg.click("#plan")
        pg.wait_for_selector("#metrics tr[data-algorithm]")
        c = pg.locator("#canvas").bounding_box()
        assert c["y"] >= 0 and c["y"] + c["height"] <= 700, c
        assert pg.evaluate("window.scrollY") == 0
        pg.screenshot(path=str(ARTIFACTS / "layout-1024x700.png"))
    finally:
        pg.close()
