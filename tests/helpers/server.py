"""Start the real service (``planner serve``, as the README and the Dockerfile do) on a free
loopback port, for tests that need a real HTTP server."""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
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
