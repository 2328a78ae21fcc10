"""The page's fleet and live modes, end to end in headless Chromium: robots placed by hand
or at random, a fleet plan played back and drawn with its legend, and a live session."""
import json
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.helpers.browser import ARTIFACTS, choose_map, click_cell
# the shared fixtures, found by pytest under these names
from tests.helpers.browser import browser, page, server  # noqa: F401

pytestmark = pytest.mark.browser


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
        with page.expect_request(lambda r: r.url.endswith("/v1/fleet/plan")) as sent:
            page.click("#fleet-plan")
        robots = sent.value.post_data_json["robots"]
        cells = [c for r in robots for c in (r["start"], r["goal"])]
        assert len(cells) == 400
        assert all(labels[c["y"], c["x"]] == biggest for c in cells)


PIXEL = """([x, y]) => Array.from(document.getElementById('canvas').getContext('2d')
    .getImageData(Math.round(x), Math.round(y), 1, 1).data.slice(0, 3))"""


def _assert_headings_goals_and_counts(page, info):
    """Each robot has a dark mark ahead of it (its heading) and none behind; a robot with
    an errand has its goal cell tinted; the page's count of errands done is the
    session's."""
    s = page.evaluate("document.getElementById('canvas').width") / 30
    ahead = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}
    # where the page drew them: each robot's pose after the last step's first action
    for x, y, h in json.loads(page.get_attribute("#canvas", "data-poses")):
        cx, cy = (x + 0.5) * s, (y + 0.5) * s
        dx, dy = ahead[h]

        def darkest(sign):
            return min(sum(page.evaluate(PIXEL, [cx + sign * dx * k, cy + sign * dy * k]))
                       for k in np.linspace(s * 0.1, s * 0.4, 7))
        assert darkest(+1) < 120 < darkest(-1), ((x, y, h), darkest(1), darkest(-1))
    errands = {e["id"]: e for e in httpx.get(
        page.url.rstrip("/") + f"/v1/fleets/{info['fleet_id']}/errands").json()["errands"]}
    tinted = 0
    for r in info["robots"]:
        e = errands.get(r["errand"])
        if e is not None and e["status"] == "assigned":
            c = e["cells"][-1]
            tinted += page.evaluate(PIXEL, [(c["x"] + 0.5) * s, (c["y"] + 0.5) * s]) != \
                [255, 255, 255]
    assert tinted >= 1, "no goal drawn"
    page.wait_for_function(
        f"Number(document.getElementById('live-chart').dataset.finished) === "
        f"{info['counts']['done']}", timeout=10000)
    assert f"{info['counts']['done']} errands done" in page.text_content("#live-status")


def test_live_fleet_runs_streams_and_takes_a_map_edit(page, server):
    """Live mode: a session on the shown map runs step after step, its robots drawn with
    their heading and goal, its event stream fills the chart (errands finished per step)
    and the count the status gives (one source), pause holds it, a cell blocked with the
    mouse is a map edit the next step plans on, and Stop ends the session and deletes the
    map Start stored."""
    choose_map(page, "paper-outdoor-30")
    page.fill("#live-n", "8")
    page.fill("#live-ms", "120")
    page.click("#live-start")
    page.wait_for_function("document.getElementById('canvas').dataset.live")
    fid = page.get_attribute("#canvas", "data-live")
    page.wait_for_function("Number(document.getElementById('live-chart').dataset.steps) >= 10",
                           timeout=60000)
    assert page.get_attribute("#canvas", "data-robots") == "8"
    page.click("#live-pause")                      # paused: what is drawn holds still
    page.wait_for_function("document.getElementById('canvas').dataset.paused === 'true'")
    time.sleep(1.0)                                # the step in flight lands
    info = httpx.get(f"{server}/v1/fleets/{fid}").json()
    assert info["counts"]["robots"] == 8 and info["step"] >= 10
    _assert_headings_goals_and_counts(page, info)
    page.screenshot(path=str(ARTIFACTS / "live-fleet-paused.png"))
    page.click("#live-pause")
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
    status = page.text_content("#live-status")
    assert status.startswith("Stopped after") and "error" not in \
        page.get_attribute("#live-status", "class"), status
    for _ in range(50):
        gone = httpx.get(f"{server}/v1/fleets/{fid}").status_code == 404 and not any(
            m["map_id"].startswith("live-") for m in httpx.get(server + "/v1/maps").json()["maps"])
        if gone:
            break
        time.sleep(0.1)
    assert httpx.get(f"{server}/v1/fleets/{fid}").status_code == 404
    assert gone, "the map Start stored is deleted with its session"


def test_the_map_zooms_and_pans_and_a_click_lands_on_the_cell_under_it(page):
    """The wheel zooms about the mouse until a cell of the 300 × 200 warehouse is at
    least 8 screen pixels; shift-drag pans; a click then sets the cell under the mouse
    (what the plan request carries); a double click shows the whole map again."""
    choose_map(page, "warehouse-300x200")
    box = page.locator("#canvas").bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.6)
    for _ in range(12):
        page.mouse.wheel(0, -240)
    page.wait_for_function("Number(document.getElementById('canvas').dataset.view"
                           ".split(',')[0]) > 1")

    def view():
        z, x, y = map(float, page.get_attribute("#canvas", "data-view").split(","))
        return z, x, y

    width = page.evaluate("document.getElementById('canvas').width")
    z, x0, y0 = view()
    cell_px = box["width"] / 300 * z
    assert cell_px >= 8, (z, cell_px)
    page.keyboard.down("Shift")
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5, steps=5)
    page.mouse.up()
    page.keyboard.up("Shift")
    z, x, y = view()
    assert (x, y) != (x0, y0), "shift-drag pans"
    # a free cell near the middle of the view, clicked where the view shows it
    sx, sy = box["width"] * 0.5, box["height"] * 0.5
    k = width / box["width"]
    px, py = (sx * k + x) / z, (sy * k + y) / z           # map pixels under it
    cx, cy = int(px / (width / 300)), int(py / (width / 300))
    page.check("input[name=tool][value=start]")
    page.mouse.click(box["x"] + sx, box["y"] + sy)
    with page.expect_request(lambda r: r.url.endswith("/v1/plan")) as req:
        page.click("#plan")
    start = json.loads(req.value.post_data)["start"]
    assert (start["x"], start["y"]) == (cx, cy), (start, cx, cy, z)
    page.mouse.dblclick(box["x"] + 5, box["y"] + 5)
    assert view()[0] == 1.0


def _lorr_run(blocked: np.ndarray, n: int, steps: int, seed: int = 0):
    """A League of Robot Runners output of ``n`` robots on ``blocked`` (rows, columns)
    for ``steps`` steps, by the test's own rules (F only onto a free cell), and each
    robot's (column, row, heading) after every step."""
    rng = np.random.default_rng(seed)
    h_, w_ = blocked.shape
    free = np.argwhere(~blocked)
    pick = free[rng.choice(len(free), n, replace=False)]
    x, y, h = pick[:, 1].copy(), pick[:, 0].copy(), rng.integers(0, 4, n)
    ahead = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    start = [[int(r), int(c), "ESWN"[int(d)]] for (r, c), d in zip(pick, h)]
    acts, poses = [[] for _ in range(n)], []
    for _ in range(steps):
        a = rng.choice(np.array(list("FFFRCW")), n)
        nx, ny = x + ahead[h, 0], y + ahead[h, 1]
        ok = (a == "F") & (nx >= 0) & (ny >= 0) & (nx < w_) & (ny < h_)
        ok[ok] &= ~blocked[ny[ok], nx[ok]]
        a[(a == "F") & ~ok] = "W"
        x, y = np.where(ok, nx, x), np.where(ok, ny, y)
        h = np.where(a == "R", (h + 1) % 4, np.where(a == "C", (h + 3) % 4, h))
        for i in range(n):
            acts[i].append(str(a[i]))
        poses.append(np.stack([x, y, h], 1))
    run = {"actionModel": "MAPF_T", "teamSize": n, "start": start,
           "actualPaths": [",".join(r) for r in acts]}
    return run, poses


def test_a_recorded_run_of_10000_robots_replays_and_seeks(page, server, tmp_path):
    """A League of Robot Runners output (10,000 robots, made here by the test's own rules)
    opened in the page plays, and the slider seeks to any step: the robots are where the
    test's rules put them. While it plays the map is not drawn again (a frame draws the
    robots over the map's bitmap); the frames a second and the milliseconds a frame are
    printed (docs/BENCHMARKS.md has them: a machine's load moves them, not the code)."""
    from planner_core.formats import decode_map_bytes
    choose_map(page, "warehouse-300x200")
    blocked = decode_map_bytes(httpx.get(server + "/v1/maps/warehouse-300x200/image").content
                               ).blocked
    run, poses = _lorr_run(blocked, 10_000, 200)
    path = tmp_path / "run.json"
    path.write_text(json.dumps(run))
    page.set_input_files("#replay-file", str(path))
    page.wait_for_function("document.getElementById('canvas').dataset.replayStep === '0'",
                           timeout=60000)
    page.select_option("#replay-speed", "50")
    bitmaps = page.get_attribute("#canvas", "data-bitmaps")
    page.click("#replay-play")
    page.wait_for_function("Number(document.getElementById('canvas').dataset.fps) > 0",
                           timeout=30000)
    time.sleep(3)
    fps = float(page.get_attribute("#canvas", "data-fps"))
    frame_ms = float(page.get_attribute("#canvas", "data-frame-ms"))
    page.screenshot(path=str(ARTIFACTS / "replay-10000.png"))
    if page.text_content("#replay-play") == "Pause":
        page.click("#replay-play")                 # pause (unless it reached the end)
    print(f"replay of 10,000 robots: {fps:.0f} frames/s, {frame_ms:.2f} ms a frame")
    assert int(page.get_attribute("#canvas", "data-replay-step")) > 20     # it played
    assert page.get_attribute("#canvas", "data-bitmaps") == bitmaps, "the map was redrawn"
    for t in (137, 5, 200, 64):
        page.evaluate(f"""() => {{ const r = document.getElementById('replay-t');
            r.value = '{t}'; r.dispatchEvent(new Event('input')); }}""")
        assert page.get_attribute("#canvas", "data-replay-step") == str(t)
        sample = json.loads(page.get_attribute("#canvas", "data-replay-sample"))
        assert sample == poses[t - 1][:5].tolist(), (t, sample, poses[t - 1][:5].tolist())


def test_running_sessions_are_listed_and_one_is_watched(page, server):
    """The key's running sessions at a glance (robots, errands a minute, last change);
    Watch shows one on its map, its robots moving with its steps (made here, by another
    client), and Stop stops watching without ending it."""
    robots = [{"id": f"w{i}", "cell": {"x": 2 + 3 * i, "y": 2}, "heading": 0}
              for i in range(4)]
    fid = httpx.post(server + "/v1/fleets", json={"map_id": "paper-outdoor-30",
                                                  "robots": robots}).json()["fleet_id"]
    page.click("#live-list")
    item = page.locator(f"#live-sessions li[data-fleet='{fid}']")
    item.wait_for()
    assert "4 robots" in item.text_content() and "errands a minute" in item.text_content()
    item.locator("button").click()
    page.wait_for_function(f"document.getElementById('canvas').dataset.live === '{fid}'")
    page.wait_for_function("document.getElementById('canvas').dataset.robots === '4'")
    for t in range(3):                                  # the dispatcher steps it
        r = httpx.post(f"{server}/v1/fleets/{fid}/step", json={"step": t, "robots": robots})
        assert r.status_code == 200, r.text
    page.wait_for_function("document.getElementById('live-status').textContent"
                           ".startsWith('step 3')", timeout=30000)
    page.click("#live-stop")
    assert "goes on" in page.text_content("#live-status")
    assert httpx.get(f"{server}/v1/fleets/{fid}").status_code == 200
    httpx.delete(f"{server}/v1/fleets/{fid}")


def test_a_sessions_event_log_replays(page, server, tmp_path):
    """A session's event log (the stream's text, as a client recorded it: here one event
    the server sent, then two more in its format) replays on the session's map."""
    robots = [{"id": f"v{i}", "cell": {"x": 2 + 3 * i, "y": 2}, "heading": 0}
              for i in range(3)]
    fid = httpx.post(server + "/v1/fleets", json={"map_id": "paper-outdoor-30",
                                                  "robots": robots}).json()["fleet_id"]
    assert httpx.post(f"{server}/v1/fleets/{fid}/step",
                      json={"step": 0, "robots": robots}).status_code == 200
    first = httpx.get(f"{server}/v1/fleets/{fid}/events", params={"limit": 1}).text
    httpx.delete(f"{server}/v1/fleets/{fid}")
    event = json.loads(next(line[5:] for line in first.splitlines()
                            if line.startswith("data:")))
    frames = [[(r["x"], r["y"], r["heading"]) for r in event["robots"]]]
    log = first
    for t in (1, 2):                               # the robots move east a cell a step
        event["robots"] = [{**r, "x": r["x"] + t} for r in json.loads(
            next(line[5:] for line in first.splitlines() if line.startswith("data:")))["robots"]]
        event["step"] = t
        frames.append([(r["x"], r["y"], r["heading"]) for r in event["robots"]])
        log += f"id: {t}\nevent: step\ndata: {json.dumps(event)}\n\n"
    path = tmp_path / "events.txt"
    path.write_text(log)
    choose_map(page, "paper-outdoor-30")
    page.set_input_files("#replay-file", str(path))
    page.wait_for_function("document.getElementById('canvas').dataset.replayStep === '0'")
    for t in (2, 0, 1):
        page.evaluate(f"""() => {{ const r = document.getElementById('replay-t');
            r.value = '{t}'; r.dispatchEvent(new Event('input')); }}""")
        sample = json.loads(page.get_attribute("#canvas", "data-replay-sample"))
        assert sample == [list(p) for p in frames[t]], (t, sample)
