"""Headless Chromium (Debian's, driven by Playwright) against a real server: the fixtures
and steps the browser tests share. Screenshots go to test-artifacts/ (not committed)."""
import os
from pathlib import Path

import pytest

from tests.helpers.server import running_server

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
