"""Start the real service (``planner serve``, as the README and the Dockerfile do) on a free
loopback port, for tests that need a real HTTP server."""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import httpx


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def planner_command() -> list[str]:
    exe = shutil.which("planner")
    return [exe] if exe else [sys.executable, "-m", "planner_cli"]


@contextmanager
def running_server(data_dir, ready_timeout: float = 300.0, all_kernels: bool | None = None,
                   loop_watch: Path | None = None, **env):
    """``(base URL, process)`` of a server on ``data_dir``; ``env`` sets PLANNER_* settings.
    It is ready when ``/readyz`` is 200 and, with ``all_kernels`` (default: unless
    ``warm_up`` is off, when kernels compile on first use), every kernel group is warm.
    Its stdout (the access log) and stderr go to files beside ``data_dir``, named by
    ``proc.stdout_path`` and ``proc.stderr_path`` (a pipe nobody reads would stall it)."""
    if all_kernels is None:
        all_kernels = str(env.get("warm_up", "true")).lower() != "false"
    port = free_port()
    e = {**os.environ, "PLANNER_DATA_DIR": str(data_dir), "PLANNER_HOST": "127.0.0.1",
         "PLANNER_PORT": str(port), **{f"PLANNER_{k.upper()}": str(v) for k, v in env.items()}}
    logs = Path(data_dir).parent
    logs.mkdir(parents=True, exist_ok=True)
    out_path, err_path = logs / f"server-{port}.out", logs / f"server-{port}.err"
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        command = planner_command() if loop_watch is None else [
            sys.executable, "-m", "tests.helpers.loopwatch", str(loop_watch)]
        proc = subprocess.Popen(command + ["serve"], env=e, stdout=out, stderr=err,
                                cwd=None if loop_watch is None else Path(__file__).parents[2])
    proc.stdout_path, proc.stderr_path = out_path, err_path
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + ready_timeout
        while True:
            if proc.poll() is not None:
                raise RuntimeError("server exited: " + err_path.read_text()[-2000:])
            try:
                r = httpx.get(base + "/readyz", timeout=1)
                # ready, and (unless asked not to wait) every kernel group compiled
                if r.status_code == 200 and (not all_kernels or all(
                        k["ready"] for k in r.json()["kernels"].values())):
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("server not ready in time")
            time.sleep(0.2)
        yield base, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def kill_during(proc: subprocess.Popen, call, after_s: float) -> None:
    """Send ``call()`` (a request to the server ``proc``; its HTTP errors ignored) and
    SIGKILL the server ``after_s`` seconds later, while it works on it."""
    def send():
        try:
            call()
        except httpx.HTTPError:
            pass
    th = threading.Thread(target=send)
    th.start()
    time.sleep(after_s)
    proc.send_signal(signal.SIGKILL)
    proc.wait(20)
    th.join()


@contextmanager
def replicas_on_redis(tmp):
    """Redis and two replicas on it (``tmp``: a folder for their data): ``(redis, (a,
    process a), (b, process b))``."""
    from tests.helpers.redis_server import running_redis
    with running_redis(tmp / "redis") as redis, \
            running_server(tmp / "a", store_url=redis.url, warm_up="false") as (a, pa), \
            running_server(tmp / "b", store_url=redis.url, warm_up="false") as (b, pb):
        yield redis, (a, pa), (b, pb)
