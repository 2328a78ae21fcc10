"""``python -m tests.helpers.loopwatch OUT serve ...``: ``planner serve`` with every event-loop
callback timed in the loop thread's own CPU time, so that a test can tell work done on the
loop from a loop that merely waited (for the GIL, or for a core on a busy machine): the
first counts in CPU time, the second does not. Each callback that used more than
``FLOOR_S`` of CPU is appended to OUT as a JSON line: ``cpu_ms``, ``gc_ms`` (the part of
it spent in Python's garbage collector, which runs in whichever thread happens to
allocate), ``wall_ms``, ``callback``, and ``stack``, the loop thread's innermost frames
sampled once the callback had run ``SAMPLE_S`` (empty for a shorter one, or when C code
held the GIL all along).

The timing wraps asyncio's ``Handle._run``, through which every callback, task step and
protocol event of the standard loop passes; uvloop runs those from C, so this process uses
the standard loop. The application's code on the loop is the same under either."""
from __future__ import annotations

import asyncio.events
import gc
import json
import sys
import threading
import time
import traceback
from pathlib import Path

FLOOR_S, SAMPLE_S = 0.002, 0.01


class Watch:
    """The callback running on the loop (its start, wall clock) and a sampler thread that
    takes its stack once it has run ``SAMPLE_S``."""

    def __init__(self, path: str):
        self.out = open(path, "a", buffering=1)
        self.started: float | None = None
        self.sampled: tuple[float, list[str]] | None = None    # (the callback's start, stack)
        self.loop_thread = threading.get_ident()
        self.gc_s, self._gc_start = 0.0, 0.0       # collector time in the loop thread
        gc.callbacks.append(self._gc)
        threading.Thread(target=self._sample, daemon=True).start()

    def _gc(self, phase: str, info: dict) -> None:
        if threading.get_ident() != self.loop_thread:
            return
        if phase == "start":
            self._gc_start = time.thread_time()
        else:
            self.gc_s += time.thread_time() - self._gc_start

    def _sample(self) -> None:
        while True:
            time.sleep(SAMPLE_S / 2)
            started = self.started
            if started is None or time.perf_counter() - started < SAMPLE_S or \
                    (self.sampled and self.sampled[0] == started):
                continue
            frame = sys._current_frames().get(self.loop_thread)
            stack = [f"{f.filename.rsplit('/', 2)[-1]}:{f.lineno} {f.name}"
                     for f in traceback.extract_stack(frame)[-12:]] if frame else []
            if self.started == started:                   # still the same callback
                self.sampled = started, stack

    def run(self, handle, run):
        cpu, collected = time.thread_time(), self.gc_s
        self.started = wall = time.perf_counter()
        try:
            return run(handle)
        finally:
            self.started, cpu = None, time.thread_time() - cpu
            if cpu > FLOOR_S:
                stack = self.sampled[1] if self.sampled and self.sampled[0] == wall else []
                self.out.write(json.dumps({
                    "cpu_ms": round(cpu * 1000, 2),
                    "gc_ms": round((self.gc_s - collected) * 1000, 2),
                    "wall_ms": round((time.perf_counter() - wall) * 1000, 2),
                    "callback": repr(handle)[:300], "stack": stack}) + "\n")


def install(path: str) -> None:
    watch, run = Watch(path), asyncio.events.Handle._run
    asyncio.events.Handle._run = lambda handle: watch.run(handle, run)


def slowest(path: Path, n: int = 5) -> list[dict]:
    """The ``n`` callbacks that used the most CPU outside the garbage collector, most
    first (``own_ms``)."""
    lines = path.read_text().splitlines() if path.exists() else []
    rows = [{**r, "own_ms": round(r["cpu_ms"] - r["gc_ms"], 2)} for r in map(json.loads, lines)]
    return sorted(rows, key=lambda r: -r["own_ms"])[:n]


if __name__ == "__main__":
    sys.modules["uvloop"] = None          # uvicorn's "auto" loop falls back to asyncio's
    install(sys.argv[1])
    from planner_cli import main
    sys.exit(main(sys.argv[2:]))
