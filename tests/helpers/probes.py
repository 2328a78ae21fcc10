"""Instruments for the tests against a real server: a liveness probe that records how long
/healthz takes while something else runs, hostile maps, raw sockets."""
from __future__ import annotations

import multiprocessing
import socket
import threading
import time

import numpy as np


class Liveness:
    """Polls ``/healthz`` every ``every`` seconds on new connections (raw sockets, as a
    kubelet does: an httpx client adds ~20 ms of its own setup) while in the ``with``
    block; ``worst`` is the longest answer time (s), ``failures`` the polls that got no
    200 within ``timeout``."""

    def __init__(self, base: str, every: float = 0.02, timeout: float = 5.0):
        self.base, self.every, self.timeout = base, every, timeout
        self.times: list[float] = []
        self.failures = 0
        #: what the failed polls got (an answer's first bytes, or the error)
        self.errors: list[str] = []
        self._stop = threading.Event()

    def _run(self):
        while not self._stop.is_set():
            t0 = time.monotonic()
            try:
                with connect(self.base) as s:
                    s.settimeout(self.timeout)
                    s.sendall(b"GET /healthz HTTP/1.1\r\nHost: probe\r\n\r\n")
                    got = s.recv(4096)
                    ok = got.startswith(b"HTTP/1.1 200")
            except OSError as e:
                ok, got = False, repr(e).encode()
            self.times.append(time.monotonic() - t0)
            self.failures += not ok
            if not ok:
                self.errors.append(got[:120].decode(errors="replace"))
            self._stop.wait(self.every)

    def __enter__(self):
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(10)

    @property
    def worst(self) -> float:
        return max(self.times) if self.times else float("nan")


def _probe_process(base, every, timeout, stop, out):
    live = Liveness(base, every, timeout)
    live._stop = stop
    live._run()
    out.send((live.times, live.failures))


class LivenessProcess(Liveness):
    """:class:`Liveness` from a process of its own, so that the test process's own work
    (generating cases, parsing answers) cannot delay the probe's thread and be counted as
    the server's."""

    def __enter__(self):
        ctx = multiprocessing.get_context("spawn")
        self._stop, (self._recv, send) = ctx.Event(), ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_probe_process, daemon=True,
                                 args=(self.base, self.every, self.timeout, self._stop, send))
        self._proc.start()
        return self

    def __exit__(self, *exc):
        if self._proc is None:                # collected already
            return
        self._stop.set()
        if self._recv.poll(30):
            self.times, self.failures = self._recv.recv()
        self._proc.join(10)
        self._proc = None

    def collect(self) -> None:
        """Stop probing and take the figures (the process ends)."""
        self.__exit__(None, None, None)


def zigzag(n: int) -> np.ndarray:
    """A corridor maze: walls on every odd row with a gap at alternating ends, so the only
    path from the top-left to the bottom row runs the whole width each time (~n²/2 cells)."""
    blocked = np.zeros((n, n), bool)
    for i, y in enumerate(range(1, n - 1, 2)):
        blocked[y, :] = True
        blocked[y, n - 1 if i % 2 == 0 else 0] = False
    return blocked


def connect(base: str) -> socket.socket:
    host, port = base.rsplit("//", 1)[1].split(":")
    return socket.create_connection((host, int(port)), timeout=10)


def closed_within(sock: socket.socket, seconds: float) -> bool:
    """True when the server closes ``sock`` within ``seconds`` (reads until EOF)."""
    sock.settimeout(seconds)
    try:
        while sock.recv(65536):
            pass
        return True
    except (socket.timeout, TimeoutError):
        return False
    except OSError:
        return True
