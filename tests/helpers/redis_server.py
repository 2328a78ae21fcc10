"""A real redis-server (Debian's) on a loopback port in a temporary directory, with the
durability the docs ask for (appendonly, fsync on every write)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from contextlib import contextmanager

import pytest

from tests.helpers.server import free_port


def redis_binary() -> str:
    exe = shutil.which("redis-server")
    if exe is None:
        if os.environ.get("CI"):
            raise RuntimeError("CI needs Debian's redis-server (.ci/run installs it)")
        pytest.skip("redis-server is not installed")
    return exe


class RedisProcess:
    def __init__(self, directory, port: int | None = None):
        self.dir, self.port = directory, port or free_port()
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> "RedisProcess":
        os.makedirs(self.dir, exist_ok=True)
        self.proc = subprocess.Popen(
            [redis_binary(), "--port", str(self.port), "--bind", "127.0.0.1", "--dir",
             str(self.dir), "--appendonly", "yes", "--appendfsync", "always", "--save", "",
             "--protected-mode", "no"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        import redis
        deadline = time.monotonic() + 20
        while True:
            try:
                if redis.Redis(host="127.0.0.1", port=self.port, socket_timeout=1).ping():
                    return self
            except redis.RedisError:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    raise RuntimeError("redis-server did not start")
                time.sleep(0.05)

    def kill(self, sig=signal.SIGKILL) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(20)


@contextmanager
def running_redis(directory):
    r = RedisProcess(directory).start()
    try:
        yield r
    finally:
        r.kill(signal.SIGTERM)
