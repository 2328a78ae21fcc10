"""The page, end to end in headless Chromium (Debian's, driven by Playwright): pick a map,
set start and goal with the mouse, plan, compare, upload, see errors. Screenshots go to
test-artifacts/ (not committed)."""
import os
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from planner_core.formats.movingai import rows_to_blocked
from tests.helpers.api import rows_png
from tests.helpers.oracle import distances
from tests.helpers.server import running_server

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"

if not Path(CHROMIUM).exists():
    if os.environ.get("CI"):
        raise RuntimeError("CI needs Debian's chromium for the browser tests (.ci/run installs it)")
    pytest.skip("Debian's chromium is not installed", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("page")) as (base, proc):
        yield base


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    ARTIFACTS.mkdir(exist_ok=True)
    # Playwright's wait_for_function evaluates strings, which the page's policy forbids;
    # test_pages_work_without_internet loads the page under the policy
    pg = browser.new_page(viewport={"width": 1400, "height": 1000}, bypass_csp=True)
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server + "/")
    pg.wait_for_function("document.getElementById('map-select').options.length > 1")
    yield pg
    assert not errors, errors
    pg.close()


def choose_map(pg, map_id):
    pg.select_option("#map-select", map_id)
    pg.wait_for_function("document.getElementById('message').textContent.includes('Set start')")


def click_cell(pg, x, y, w, h, tool=None):
    if tool:
        pg.check(f"input[name=tool][value={tool}]")
    pg.locator("#canvas").scroll_into_view_if_needed()
    box = pg.locator("#canvas").bounding_box()
    pg.mouse.click(box["x"] + (x + 0.5) * box["width"] / w,
                   box["y"] + (y + 0.5) * box["height"] / h)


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
    click_cell(page, 0, 0, 10, 5, tool="start")
    click_cell(page, 9, 4, 10, 5, tool="goal")
    page.select_option("#algorithm", "dijkstra")
    page.click("#plan")
    page.wait_for_selector("#metrics tr[data-algorithm='dijkstra']")
    want = distances(rows_to_blocked(rows), (0, 0))[4, 9]
    assert metric(page, "dijkstra", "length") == pytest.approx(want, abs=0.01)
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
    click_cell(page, 0, 4, 12, 5, tool="start")
    click_cell(page, 11, 4, 12, 5, tool="goal")
    page.select_option("#algorithm", "astar")
    page.click("#plan")
    page.wait_for_selector("#metrics tr[data-algorithm='astar']")
    straight = metric(page, "astar", "length")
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


def _fleet_answer(page):
    with page.expect_response(lambda r: r.url.endswith("/v1/fleet/plan")) as resp:
        page.click("#fleet-plan")
    assert resp.value.status == 200, resp.value.text()
    page.wait_for_selector("#metrics td[data-metric='sum_of_costs']")
    return resp.value.json()


def test_fleet_mode_plans_and_animates(page, server):
    """Random robots on a bundled map: the plan the page gets passes the fleet checker,
    the table shows its metrics, and play and the slider move the robots."""
    choose_map(page, "paper-outdoor-30")
    page.fill("#fleet-n", "10")
    page.click("#fleet-random")
    assert page.get_attribute("#canvas", "data-robots") == "10"
    page.select_option("#fleet-algorithm", "lacam")
    page.fill("#fleet-time", "300")
    body = _fleet_answer(page)
    assert "no conflicts" in page.inner_text("#message")
    m = body["metrics"]
    assert float(page.inner_text("#metrics td[data-metric='sum_of_costs']")) == m["sum_of_costs"]
    assert float(page.inner_text("#metrics td[data-metric='robots']")) == 10
    # the page asked without paths: rebuild them from waypoints as the page animates them,
    # and check them with the independent checker
    from planner_core.fleet import validate_fleet
    from planner_core.formats import decode_map_bytes
    blocked = decode_map_bytes(httpx.get(server + "/v1/maps/paper-outdoor-30/image").content
                               ).blocked
    paths = []
    for rp in body["robots"]:
        w = rp["waypoints"]
        cells = [(w[0]["x"], w[0]["y"])]
        for a, b in zip(w, w[1:]):
            run = abs(b["x"] - a["x"]) + abs(b["y"] - a["y"])
            while len(cells) - 1 < b["t"] - run:
                cells.append(cells[-1])
            for k in range(1, run + 1):
                f = k / run
                cells.append((round(a["x"] + f * (b["x"] - a["x"])),
                              round(a["y"] + f * (b["y"] - a["y"]))))
        paths.append(cells)
    req = [(p[0], p[-1]) for p in paths]
    rep = validate_fleet(blocked, [s for s, _ in req], [g for _, g in req], paths)
    assert rep.valid, rep.errors
    assert rep.sum_of_costs == m["sum_of_costs"]
    page.screenshot(path=str(ARTIFACTS / "fleet-start.png"))
    # the slider shows a later moment; play runs to the end
    page.fill("#time", str(m["makespan"] // 2))
    page.dispatch_event("#time", "input")
    assert page.inner_text("#time-label").startswith(f"t = {m['makespan'] // 2}")
    page.screenshot(path=str(ARTIFACTS / "fleet-middle.png"))
    page.click("#play")
    assert page.inner_text("#play") == "Pause"
    page.wait_for_function("document.getElementById('play').textContent === 'Play'",
                           timeout=30000)
    assert page.inner_text("#time-label") == f"t = {m['makespan']:.1f} / {m['makespan']}"


def test_fleet_robots_placed_by_hand_and_errors(page):
    page.fill("#new-w", "9")
    page.fill("#new-h", "3")
    page.click("#new-grid")
    for x in range(9):                         # an aisle: row 1 open, a pocket at (4, 2)
        if x != 4:
            click_cell(page, x, 2, 9, 3, tool="draw")
        click_cell(page, x, 0, 9, 3, tool="draw")
    click_cell(page, 0, 1, 9, 3, tool="robot")
    click_cell(page, 8, 1, 9, 3)
    click_cell(page, 8, 1, 9, 3)
    click_cell(page, 0, 1, 9, 3)
    assert page.get_attribute("#canvas", "data-robots") == "2"
    page.select_option("#fleet-algorithm", "cbs")
    body = _fleet_answer(page)
    assert body["metrics"]["optimal"] and page.inner_text(
        "#metrics tr[data-algorithm='cbs'] td:last-child") == "yes"
    # two robots on one start: the error names both
    page.click("#fleet-clear")
    click_cell(page, 1, 1, 9, 3, tool="robot")
    click_cell(page, 3, 1, 9, 3)
    click_cell(page, 1, 1, 9, 3)
    click_cell(page, 5, 1, 9, 3)
    page.click("#fleet-plan")
    page.wait_for_function("document.getElementById('message').className === 'error'")
    text = page.inner_text("#message")
    assert "Two robots share a start or a goal" in text and "r1" in text and "r2" in text
    page.screenshot(path=str(ARTIFACTS / "fleet-error.png"))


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


def _robot_rgb(i: int) -> tuple[int, int, int]:
    """The page's robot colour i, hsl((i · 137.508) mod 360, 72%, 42%), as RGB."""
    import colorsys
    r, g, b = colorsys.hls_to_rgb(((i * 137.508) % 360) / 360, 0.42, 0.72)
    return round(r * 255), round(g * 255), round(b * 255)


def test_fleet_robots_are_drawn_with_a_legend_ids_and_png(page, server, tmp_path):
    """Robots are discs of at least 6 px radius, counted in a screenshot of the canvas by
    their colour; the legend explains them; hovering one names it; Download PNG saves
    the picture shown."""
    from PIL import Image
    choose_map(page, "paper-outdoor-30")
    page.fill("#fleet-n", "8")
    page.click("#fleet-random")
    page.fill("#fleet-time", "300")
    body = _fleet_answer(page)
    shot = tmp_path / "canvas.png"
    page.locator("#canvas").screenshot(path=str(shot))
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    scale = img.shape[1] / page.evaluate("document.getElementById('canvas').width")
    for i in range(3):
        near = (np.abs(img - np.array(_robot_rgb(i))).max(axis=2) <= 10).sum()
        radius = 6 * scale                       # the page's smallest robot radius, px
        assert near >= 0.5 * np.pi * radius ** 2, (i, near)
    legend = page.inner_text("#legend")
    assert "robot (8; hover for its id)" in legend and "its goal" in legend
    first = body["robots"][0]["waypoints"][0]
    box = page.locator("#canvas").bounding_box()
    page.mouse.move(box["x"] + (first["x"] + 0.5) * box["width"] / 30,
                    box["y"] + (first["y"] + 0.5) * box["height"] / 30)
    page.wait_for_function("document.getElementById('canvas').title !== ''")
    assert page.get_attribute("#canvas", "title") == body["robots"][0]["id"]
    with page.expect_download() as dl:
        page.click("#dl-png")
    data = Path(dl.value.path()).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert Image.open(dl.value.path()).size == (
        page.evaluate("document.getElementById('canvas').width"),
        page.evaluate("document.getElementById('canvas').height"))
    page.screenshot(path=str(ARTIFACTS / "fleet-robots.png"))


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


def test_random_robots_stay_in_the_largest_connected_region(page, server):
    """paper-outdoor-30 has free pockets walled in: Random places robots only where they
    can all reach each other (4 neighbours), so every random fleet is solvable."""
    from scipy import ndimage
    from planner_core.formats import decode_map_bytes
    blocked = decode_map_bytes(httpx.get(server + "/v1/maps/paper-outdoor-30/image").content
                               ).blocked
    labels, n = ndimage.label(~blocked)          # 4-connected by default
    sizes = np.bincount(labels.ravel())[1:]
    assert n > 1, "the map was expected to have a walled-in pocket"
    biggest = 1 + int(np.argmax(sizes))
    choose_map(page, "paper-outdoor-30")
    page.fill("#fleet-n", "200")
    for _ in range(3):
        page.click("#fleet-random")
        cells = page.evaluate("state.fleet.robots.flatMap(r => [r.start, r.goal])")
        assert len(cells) == 400
        assert all(labels[c["y"], c["x"]] == biggest for c in cells)


def test_live_fleet_runs_streams_and_takes_a_map_edit(page, server):
    """Live mode: a session on the shown map runs step after step, its event stream fills
    the chart (errands finished per step), a cell blocked with the mouse is a map edit the
    next step plans on, and Stop ends the session."""
    choose_map(page, "paper-outdoor-30")
    page.fill("#live-n", "8")
    page.fill("#live-ms", "120")
    page.click("#live-start")
    page.wait_for_function("document.getElementById('canvas').dataset.live")
    fid = page.get_attribute("#canvas", "data-live")
    page.wait_for_function("Number(document.getElementById('live-chart').dataset.steps) >= 10",
                           timeout=60000)
    assert page.get_attribute("#canvas", "data-robots") == "8"
    info = httpx.get(f"{server}/v1/fleets/{fid}").json()
    assert info["counts"]["robots"] == 8 and info["step"] >= 10
    taken = {(r["cell"]["x"], r["cell"]["y"]) for r in info["robots"]}
    from planner_core.formats import decode_map_bytes
    blocked = decode_map_bytes(httpx.get(server + "/v1/maps/paper-outdoor-30/image").content
                               ).blocked
    y, x = next((y, x) for y, x in zip(*np.nonzero(~blocked)) if (x, y) not in taken
                and 5 < x < 25 and 5 < y < 25)
    click_cell(page, int(x), int(y), 30, 30, tool="draw")
    page.wait_for_function("document.getElementById('live-status').textContent.includes('@2')",
                           timeout=30000)
    page.wait_for_function("Number(document.getElementById('live-chart').dataset.finished) > 0",
                           timeout=90000)
    page.screenshot(path=str(ARTIFACTS / "live-fleet.png"))
    page.click("#live-stop")
    page.wait_for_function("!document.getElementById('canvas').dataset.live")
    for _ in range(50):
        if httpx.get(f"{server}/v1/fleets/{fid}").status_code == 404:
            break
        time.sleep(0.1)
    assert httpx.get(f"{server}/v1/fleets/{fid}").status_code == 404
