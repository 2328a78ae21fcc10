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

import httpx


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def planner_command() -> list[str]:
    exe = shutil.which("planner")
    return [exe] if exe else [sys.executable, "-m", "planner_cli"]


@contextmanager
def running_server(data_dir, ready_timeout: float = 180.0, **env):
    port = free_port()
    e = {**os.environ, "PLANNER_DATA_DIR": str(data_dir), "PLANNER_HOST": "127.0.0.1",
         "PLANNER_PORT": str(port), **{f"PLANNER_{k.upper()}": str(v) for k, v in env.items()}}
    proc = subprocess.Popen(planner_command() + ["serve"], env=e, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + ready_timeout
        while True:
            if proc.poll() is not None:
                raise RuntimeError("server exited: " + proc.stdout.read().decode()[-2000:])
            try:
                if httpx.get(base + "/readyz", timeout=1).status_code == 200:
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
