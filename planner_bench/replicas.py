"""Replicas for ``planner bench lifelong --replicas N``: Debian's ``redis-server`` and N
``planner serve`` processes on loopback ports sharing it, in a temporary directory; one
can be killed with SIGKILL and started again while the bench runs. Bench-time only."""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """``redis-server`` and ``n`` replicas; :attr:`urls` their base URLs."""

    def __init__(self, n: int):
        exe = shutil.which("redis-server")
        if exe is None:
            raise RuntimeError("--replicas needs Debian's redis-server")
        self.dir = Path(tempfile.mkdtemp(prefix="planner-replicas-"))
        self.redis_port = _port()
        self.redis = subprocess.Popen(
            [exe, "--port", str(self.redis_port), "--bind", "127.0.0.1", "--dir",
             str(self.dir), "--appendonly", "yes", "--save", "", "--protected-mode", "no"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.ports = [_port() for _ in range(n)]
        self.procs: list[subprocess.Popen | None] = [None] * n
        self.kills = 0
        for k in range(n):
            self._start(k)
        for k in range(n):
            self._ready(k)

    @property
    def store_url(self) -> str:
        return f"redis://127.0.0.1:{self.redis_port}/0"

    @property
    def urls(self) -> list[str]:
        return [f"http://127.0.0.1:{p}" for p in self.ports]

    def _start(self, k: int) -> None:
        env = {**os.environ, "PLANNER_STORE_URL": self.store_url,
               "PLANNER_DATA_DIR": str(self.dir / f"r{k}"), "PLANNER_HOST": "127.0.0.1",
               "PLANNER_PORT": str(self.ports[k]), "PLANNER_ACCESS_LOG": "false"}
        log = open(self.dir / f"r{k}.log", "ab")
        self.procs[k] = subprocess.Popen([sys.executable, "-m", "planner_cli", "serve"],
                                         env=env, stdout=log, stderr=log)

    def _ready(self, k: int, timeout: float = 300.0) -> None:
        until = time.monotonic() + timeout
        while time.monotonic() < until:
            try:
                if httpx.get(self.urls[k] + "/readyz", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise RuntimeError(f"replica {k} did not get ready")

    def kill_and_restart(self, k: int) -> None:
        """SIGKILL replica ``k`` now, and start it again in the background."""
        proc = self.procs[k]
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            proc.wait(20)
        self.kills += 1
        self._start(k)
        threading.Thread(target=self._ready, args=(k,), daemon=True).start()

    def close(self) -> None:
        for proc in self.procs:
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs:
            if proc is not None:
                try:
                    proc.wait(30)
                except subprocess.TimeoutExpired:
                    proc.kill()
        self.redis.send_signal(signal.SIGTERM)
        self.redis.wait(20)
        shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self) -> "Cluster":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
