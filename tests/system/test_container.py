"""The container image, built and run with podman as an operator would: it builds from the
Dockerfile (on the local python:3.11-slim stand-in of ../shared/container), becomes ready
on a read-only root filesystem, plans, runs as non-root, keeps stored maps across a
restart, and drains in-flight requests on SIGTERM. The image size, build time and
cold-start time go to test-artifacts/container.json (quoted in docs/DEPLOY.md)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.helpers.api import png
from tests.helpers.server import free_port

pytestmark = [pytest.mark.container, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "container"
PODMAN_HERE = SHARED / "podman-here"
BASE = "localhost/python:3.11-slim"
IMAGE = "localhost/gridplanner:test"
ARTIFACTS = ROOT / "test-artifacts"
REPORT: dict = {}
BIG = 2500   # an empty BIG x BIG map: Dijkstra corner to corner takes about a second


def _missing() -> str | None:
    if not PODMAN_HERE.exists():
        return f"{PODMAN_HERE} is not beside the repository"
    if not shutil.which("podman") or not Path("/usr/sbin/runc").exists():
        return "podman and runc are not installed (.ci/run installs them)"
    return None


if (why := _missing()) is not None:
    if os.environ.get("CI"):
        raise RuntimeError(f"CI must run the container tests: {why}")
    pytest.skip(why, allow_module_level=True)


def podman(*args: str, timeout: float = 900, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run([str(PODMAN_HERE), *args], capture_output=True, text=True,
                          timeout=timeout, check=check)


def wait_ready(base: str, timeout: float = 120.0) -> float:
    """Seconds until /readyz answers 200."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            if httpx.get(base + "/readyz", timeout=1).status_code == 200:
                return time.monotonic() - t0
        except httpx.HTTPError:
            pass
        time.sleep(0.05)
    raise AssertionError(f"{base} not ready within {timeout} s")


@pytest.fixture(scope="module")
def image():
    if subprocess.run(["podman", "image", "exists", BASE]).returncode != 0:
        subprocess.run([str(SHARED / "make-base-image.sh")], check=True, timeout=900)
    t0 = time.monotonic()
    r = podman("build", "--format", "docker", "--network", "host", "--from", BASE,
               "-t", IMAGE, str(ROOT), check=False)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    REPORT["build_seconds"] = round(time.monotonic() - t0, 1)
    size = podman("image", "inspect", "--format", "{{.Size}}", IMAGE).stdout.strip()
    REPORT["image_bytes"] = int(size)
    REPORT["image_mb"] = round(int(size) / 1e6, 1)
    yield IMAGE
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "container.json").write_text(json.dumps(REPORT, indent=1))
    print("\ncontainer:", json.dumps(REPORT))


@pytest.fixture(scope="module")
def container(image):
    name = f"gridplanner-test-{os.getpid()}"
    volume = f"{name}-data"
    port = free_port()
    podman("rm", "-f", name, check=False)
    t0 = time.monotonic()
    podman("run", "-d", "--name", name, "--read-only", "--network", "host",
           "--health-interval", "disable", "-e", f"PLANNER_PORT={port}",
           "-v", f"{volume}:/data", image)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_ready(base)
        REPORT["cold_start_to_ready_seconds"] = round(time.monotonic() - t0, 2)
        yield name, base
    finally:
        logs = podman("logs", name, check=False)
        (ARTIFACTS / "container.log").parent.mkdir(exist_ok=True)
        (ARTIFACTS / "container.log").write_text(logs.stdout + logs.stderr)
        podman("rm", "-f", "-t", "0", name, check=False)
        podman("volume", "rm", "-f", volume, check=False)


QUERY = {"map_id": "paper-maze-60", "start": {"x": 1, "y": 1}, "goal": {"x": 57, "y": 57},
         "algorithm": "astar"}


def test_ready_on_a_read_only_root_filesystem(container):
    name, base = container
    assert httpx.get(base + "/healthz").json() == {"status": "ok"}
    r = podman("exec", name, "touch", "/app/written", check=False)
    assert r.returncode != 0, "the root filesystem should be read-only"
    # the image's HEALTHCHECK command passes
    assert podman("healthcheck", "run", name, check=False).returncode == 0


def test_plans_on_a_bundled_map_and_the_alias_answers_the_same(container):
    _, base = container
    a = httpx.post(base + "/v1/plan", json=QUERY, timeout=30)
    b = httpx.post(base + "/plan", json=QUERY, timeout=30)
    assert a.status_code == b.status_code == 200, (a.text, b.text)
    assert a.json()["path"] == b.json()["path"]
    assert a.json()["optimal"] is True and len(a.json()["path"]) > 50


def test_every_kernel_comes_from_the_build_time_cache(container):
    """Every kernel group turns ready without compiling anything: numba's cache in /tmp is
    byte for byte the one the build made (a stale cache would be rewritten)."""
    name, base = container
    t0 = time.monotonic()
    while not all(k["ready"] for k in httpx.get(base + "/readyz").json()["kernels"].values()):
        assert time.monotonic() - t0 < 300, "kernels not ready"
        time.sleep(0.2)
    REPORT["all_kernels_ready_seconds"] = round(
        REPORT["cold_start_to_ready_seconds"] + time.monotonic() - t0, 2)

    def digests(root):
        return podman("exec", name, "sh", "-c",
                      f"cd {root} && find . -type f -exec md5sum {{}} + | sort").stdout
    built = digests("/opt/numba-cache")
    assert built and digests("/tmp/numba-cache") == built


def test_the_image_holds_no_toolchain_tests_or_package_caches(container):
    name, _ = container
    found = podman("exec", name, "sh", "-c",
                   "for c in gcc cc c++ as ld strip pip pip3; do command -v $c; done; "
                   "find /opt/venv -type d -name tests; find /var/lib/apt/lists /var/cache/apt -type f",
                   check=False).stdout.split()
    assert found == [], found


def test_the_access_log_is_in_the_container_logs(container):
    name, base = container
    r = httpx.post(base + "/v1/plan", json=QUERY, timeout=30)
    assert r.status_code == 200
    time.sleep(0.3)
    logs = podman("logs", name).stdout
    lines = [json.loads(ln) for ln in logs.splitlines() if ln.startswith("{")]
    mine = [ln for ln in lines if ln.get("request_id") == r.headers["x-request-id"]]
    assert mine and mine[0]["path"] == "/v1/plan" and mine[0]["status"] == 200
    assert mine[0]["bytes"] == len(r.content)


def test_runs_as_non_root(container):
    name, _ = container
    assert podman("exec", name, "id", "-u").stdout.strip() == "10001"
    status = podman("exec", name, "cat", "/proc/1/status").stdout
    uids = next(line for line in status.splitlines() if line.startswith("Uid:")).split()[1:]
    assert set(uids) == {"10001"}, uids


def test_a_stored_map_survives_a_restart(container):
    name, base = container
    rows = ["........", ".@@@@@@.", "........"]
    r = httpx.post(base + "/v1/maps", json={"map": {"format": "rows", "rows": rows},
                                            "name": "restart-check"})
    assert r.status_code == 201, r.text
    mid = r.json()["map_id"]
    podman("restart", "-t", "30", name)
    wait_ready(base)
    assert httpx.get(f"{base}/v1/maps/{mid}").json()["name"] == "restart-check"
    p = httpx.post(base + "/v1/plan", json={"map_id": mid, "start": {"x": 0, "y": 0},
                                            "goal": {"x": 7, "y": 2}, "algorithm": "astar"})
    assert p.status_code == 200 and p.json()["path"][-1] == {"x": 7, "y": 2}


def test_sigterm_finishes_in_flight_requests_within_the_grace_period(container):
    name, base = container
    big = png(np.full((BIG, BIG), 255, np.uint8))
    r = httpx.post(base + "/v1/maps", files={"map": ("big.png", big)}, timeout=60)
    assert r.status_code == 201, r.text
    mid = r.json()["map_id"]
    answers: list = []

    def slow_plan():
        answers.append(httpx.post(base + "/v1/plan", json={
            "map_id": mid, "start": {"x": 0, "y": 0}, "goal": {"x": BIG - 1, "y": BIG - 1},
            "algorithm": "dijkstra", "options": {"timeout_ms": 20000}}, timeout=60))

    t = threading.Thread(target=slow_plan)
    t.start()
    time.sleep(0.3)   # the request is in flight
    grace = 25
    t0 = time.monotonic()
    podman("stop", "-t", str(grace), name, timeout=grace + 30)
    stopped = time.monotonic() - t0
    t.join(60)
    REPORT["sigterm_stop_seconds"] = round(stopped, 2)
    state = json.loads(podman("inspect", name).stdout)[0]["State"]
    REPORT["exit_code"] = state["ExitCode"]
    assert answers and answers[0].status_code == 200, answers and answers[0].text
    assert stopped < grace, f"podman stop took {stopped:.1f} s: the container was killed"
    assert state["Status"] == "exited"
