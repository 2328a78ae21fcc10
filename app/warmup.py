"""The service's warm-up: the kernel groups (:mod:`planner_core.compiled`) compiled in the
background at start, commonest first. ``/readyz`` turns 200 once the ``grid`` group (every
A*/Dijkstra variant, the cost matrix, smoothing, clearance) is warm and says which groups
are; meanwhile, and for a group still compiling after that, a request that needs it gets
503 NOT_READY with Retry-After, never a TIMEOUT spent on compiling.

Compiling holds the GIL for long stretches (LLVM's passes), which would stall the event
loop and ``/healthz`` by up to seconds. So a child process (``planner warm``) compiles
every group into numba's on-disk cache, reporting each as it finishes, and this process
then loads that group from the cache: milliseconds of GIL at a time. A group the child
could not do is compiled here, as before."""
from __future__ import annotations

import gc
import itertools
import logging
import subprocess
import sys
import threading
import time

from planner_core import compiled
from planner_core.algorithms import Algorithm

from .errors import NotReady

log = logging.getLogger("planner")

#: the group whose readiness makes the service ready
CORE = "grid"


class Warmup:
    """Background compilation of every kernel group. With ``enabled`` False nothing runs at
    start and nothing is refused: each group compiles on its first use (:meth:`require`),
    before that request's budget starts."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.ready = threading.Event()
        self.began = time.perf_counter()
        self.thread: threading.Thread | None = None
        self.child: subprocess.Popen | None = None
        self.stopped = threading.Event()
        if not enabled:
            self.ready.set()

    def start(self) -> None:
        if self.enabled and self.thread is None:
            self.thread = threading.Thread(target=self._run, name="warm-up", daemon=True)
            self.thread.start()

    def _run(self) -> None:
        try:
            for group in itertools.chain(self._compiled_elsewhere(), compiled.GROUPS):
                if self.stopped.is_set():
                    return
                compiled.ensure(group)
                if group == CORE:
                    self.ready.set()
            log.info("every kernel warm %.1f s after start", time.perf_counter() - self.began)
        finally:
            self.ready.set()
            # what start-up made lives as long as the process: keep the garbage collector's
            # full passes from walking it again and again (each one holds every thread)
            gc.collect()
            gc.freeze()

    def _compiled_elsewhere(self):
        """The groups a child process (``planner warm``) has compiled into numba's cache,
        as it finishes each; none if it cannot run."""
        try:
            self.child = subprocess.Popen([sys.executable, "-m", "planner_cli", "warm"],
                                          stdout=subprocess.PIPE, stdin=subprocess.DEVNULL,
                                          text=True)
        except OSError as e:
            log.warning("the warm-up process did not start (%s): compiling here", e)
            return
        with self.child as child:
            for line in child.stdout:
                group = line.split(":", 1)[0]
                if group in compiled.GROUPS:
                    yield group
        if child.returncode:
            log.warning("the warm-up process ended (exit %s): compiling the rest here",
                        child.returncode)

    def stop(self) -> None:
        """End the warm-up and its child process (the service stops)."""
        self.stopped.set()
        if self.child is not None and self.child.poll() is None:
            self.child.kill()

    def require(self, *groups: str) -> float:
        """Make sure ``groups`` are compiled: while warm-up runs, NOT_READY (503,
        Retry-After) for a group not warm yet; without warm-up, compile it now. Returns
        the seconds spent compiling (no request's budget is spent on them)."""
        groups = tuple(dict.fromkeys(groups))       # each once ("grid" may be asked twice)
        if not self.enabled:
            return sum(compiled.ensure(g) for g in groups)
        pending = [g for g in groups if not compiled.ready(g)]
        if pending:
            raise NotReady(f"the {', '.join(pending)} kernels are still compiling; retry "
                           "shortly", {"pending": pending, "ready": self.warm_groups()},
                           retry_after=2 if self.ready.is_set() else 5)
        return 0.0

    def require_algorithm(self, algorithm: Algorithm) -> float:
        """:meth:`require` for a planning algorithm's groups."""
        return self.require(CORE, algorithm.successors)

    @staticmethod
    def warm_groups() -> list[str]:
        return [g for g, s in compiled.status().items() if s is not None]

    def describe(self) -> dict:
        """``/readyz``'s kernels field: each group's state, warm-up seconds and kernels
        compiled in this process."""
        here = compiled.compiled_here()
        return {g: {"ready": s is not None, "seconds": None if s is None else round(s, 2),
                    "compiled": here.get(g)} for g, s in compiled.status().items()}


