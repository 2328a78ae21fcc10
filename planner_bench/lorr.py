"""The League of Robot Runners 2023 (start-kit v1.1.5) as a simulator: its instance files,
its errand strategies and its rules, written from the start-kit's code
(``CompetitionSystem.cpp``, ``ActionModel.cpp``, ``common.h``) and sharing nothing with the
planners it judges.

Rules (action model MAPF_T). A location is ``row * cols + col``; a robot has a location and
a heading (0 east, 1 south, 2 west, 3 north) and starts facing east. Per step each robot
does ``F`` (forward in its heading), ``R`` (clockwise), ``C`` (counter-clockwise) or ``W``.
The joint action is invalid when a robot leaves the map (a forward move off a row's end
included) or enters an obstacle, two end on one location, or two swap; then every robot
waits that step and the run is no longer AllValid. A planner that gives no action in
time also makes every robot wait (and the run not AllValid). After the move, a robot on
the location of its first revealed errand finishes it; then errands are revealed until
each robot has ``numTasksReveal``: ``greedy`` gives each robot in turn the next task of
the file, ``roundrobin`` gives robot k its i-th errand at task ``(i * teamSize + k) mod
tasks`` (endless).
"""
from __future__ import annotations

import json
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

ACTION_CHARS = "FRCW"
HEADINGS = "ESWN"


class InstanceError(ValueError):
    """A LoRR instance that cannot be run, with the reason."""


@dataclass
class Instance:
    name: str
    blocked: np.ndarray                  # bool [row, col]
    starts: np.ndarray                   # locations
    tasks: np.ndarray                    # locations, file order
    reveal: int
    strategy: str
    map_file: str
    rows = property(lambda self: self.blocked.shape[0])
    cols = property(lambda self: self.blocked.shape[1])


def _lines(path: Path) -> list[str]:
    try:
        text = path.read_text()
    except OSError as e:
        raise InstanceError(f"cannot read {path}: {e.strerror}") from None
    return [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]


def read_map(path: Path) -> np.ndarray:
    """A start-kit map: MovingAI (``type``, ``height``, ``width``, ``map``) or a first line
    ``rows,cols``; ``@`` and ``T`` are obstacles."""
    lines = _lines(path)
    try:
        if lines[0].startswith("type"):
            rows, cols = int(lines[1].split()[1]), int(lines[2].split()[1])
            grid = lines[4:4 + rows]
        else:
            rows, cols = (int(v) for v in lines[0].split(",")[:2])
            grid = lines[1:1 + rows]
    except (IndexError, ValueError):
        raise InstanceError(f"{path} is not a map file") from None
    if len(grid) < rows or any(len(r) < cols for r in grid):
        raise InstanceError(f"{path}: fewer than {rows} rows of {cols} cells")
    return np.array([[c in "@T" for c in r[:cols]] for r in grid], bool)


def _locations(path: Path, count: int | None = None) -> np.ndarray:
    lines = _lines(path)
    try:
        have = int(lines[0].split(",")[0])
    except (IndexError, ValueError):
        raise InstanceError(f"{path} is not a list of locations") from None
    if count is not None and have < count:
        raise InstanceError(f"{path} holds {have} robots, fewer than teamSize {count}")
    n = have if count is None else count
    try:
        out = np.array([int(ln.split(",")[0]) for ln in lines[1:1 + n]], np.int64)
    except ValueError:
        raise InstanceError(f"{path} is not a list of locations") from None
    if len(out) < n:
        raise InstanceError(f"{path} says {n} locations but holds {len(out)}")
    return out


def load_instance(path: str | Path) -> Instance:
    """A LoRR instance JSON (``mapFile``, ``agentFile``, ``taskFile``, ``teamSize``,
    ``numTasksReveal``, ``taskAssignmentStrategy``; paths relative to the JSON file)."""
    path = Path(path)
    try:
        spec = json.loads(path.read_text())
    except OSError as e:
        raise InstanceError(f"cannot read {path}: {e.strerror}") from None
    except ValueError:
        raise InstanceError(f"{path} is not JSON") from None
    try:
        team = int(spec["teamSize"])
        files = {k: path.parent / spec[k] for k in ("mapFile", "agentFile", "taskFile")}
        strategy = spec.get("taskAssignmentStrategy", "roundrobin")
        reveal = int(spec.get("numTasksReveal", 1))
    except (KeyError, TypeError, ValueError) as e:
        raise InstanceError(f"{path}: missing or bad field {e}") from None
    if strategy not in ("greedy", "roundrobin"):
        raise InstanceError(f"{path}: taskAssignmentStrategy {strategy!r} is not greedy or "
                            "roundrobin")
    if team < 1 or reveal < 1:
        raise InstanceError(f"{path}: teamSize and numTasksReveal must be at least 1")
    blocked = read_map(files["mapFile"])
    starts = _locations(files["agentFile"], team)
    tasks = _locations(files["taskFile"])
    size = blocked.size
    for what, locs in (("robot", starts), ("task", tasks)):
        out = np.flatnonzero((locs < 0) | (locs >= size))
        if len(out):
            raise InstanceError(f"{what} {int(out[0])} is off the map ({int(locs[out[0]])})")
        bad = np.flatnonzero(blocked.ravel()[locs])
        if len(bad):
            raise InstanceError(f"{what} {int(bad[0])} is on an obstacle (location "
                                f"{int(locs[bad[0]])})")
    if len(np.unique(starts)) < len(starts):
        raise InstanceError("two robots start on one location")
    if len(tasks) == 0:
        raise InstanceError(f"{files['taskFile']} holds no task")
    return Instance(path.stem, blocked, starts, tasks, reveal, strategy,
                    str(spec["mapFile"]))


#: ``assigner(robots, their locations, pool locations, pool ages in steps) -> [(robot
#: index, pool index)]``
Assigner = Callable[[list[int], np.ndarray, np.ndarray, np.ndarray], list[tuple[int, int]]]


@dataclass
class Simulation:
    """A run of an instance under the 2023 rules; :meth:`step` applies one joint action.

    With an ``assigner`` (not a 2023 strategy: ours, for comparison) the errands come from a
    pool of the task file's next ``teamSize`` tasks (endless for roundrobin instances, the
    file once for greedy ones), and every robot short of errands is given one from the
    pool by the assigner, all at once."""
    inst: Instance
    assigner: Assigner | None = None
    loc: np.ndarray = field(init=False)
    head: np.ndarray = field(init=False)
    t: int = 0
    all_valid: bool = True
    finished: int = 0
    late_steps: int = 0
    invalid_steps: int = 0
    errors: list = field(default_factory=list)

    def __post_init__(self):
        n = len(self.inst.starts)
        self.loc = self.inst.starts.copy()
        self.head = np.zeros(n, np.int64)
        self.assigned: list[deque] = [deque() for _ in range(n)]   # (task id, location)
        self.events: list[list] = [[] for _ in range(n)]
        self.tasks_log: list = []
        self.costs = np.zeros(n, np.int64)
        self.applied: list[np.ndarray] = []
        self.planned: list[str] = []
        self._queue = deque(range(len(self.inst.tasks)))            # greedy
        self._counter = np.zeros(n, np.int64)                      # roundrobin
        self._pool: list[tuple[int, int, int]] = []   # assigner: (task id, location, since)
        self.planner_times: list[float] = []          # seconds per step, as the kit's
        self._next_id = 0
        self.finished_per_step: list[int] = []
        self._reveal()

    @property
    def n(self) -> int:
        return len(self.loc)

    def _reveal(self) -> None:
        if self.assigner is not None:
            return self._reveal_pooled()
        inst, n = self.inst, self.n
        for k in range(n):
            q = self.assigned[k]
            while len(q) < inst.reveal:
                if inst.strategy == "greedy":
                    if not self._queue:
                        break
                    tid = self._queue.popleft()
                    where = int(inst.tasks[tid])
                else:
                    i = int(self._counter[k]) * n + k
                    self._counter[k] += 1
                    tid = self._next_id
                    self._next_id += 1
                    where = int(inst.tasks[i % len(inst.tasks)])
                q.append((tid, where))
                self.events[k].append([tid, self.t, "assigned"])
                self.tasks_log.append([tid, where // inst.cols, where % inst.cols])

    def _give(self, k: int, tid: int, where: int) -> None:
        self.assigned[k].append((tid, where))
        self.events[k].append([tid, self.t, "assigned"])
        self.tasks_log.append([tid, where // self.inst.cols, where % self.inst.cols])

    def _reveal_pooled(self) -> None:
        inst, n = self.inst, self.n
        endless = inst.strategy == "roundrobin"
        pool = self._pool
        while len(pool) < n and (endless or self._next_id < len(inst.tasks)):
            pool.append((self._next_id, int(inst.tasks[self._next_id % len(inst.tasks)]),
                         self.t))
            self._next_id += 1
        short = [k for k in range(n) if len(self.assigned[k]) < inst.reveal]
        if not short or not pool:
            return
        where = np.array([w for _, w, _ in pool], np.int64)
        ages = self.t - np.array([t for _, _, t in pool], np.int64)
        given = set()
        for r, j in self.assigner(short, self.loc[short], where, ages):
            self._give(short[r], *pool[j][:2])
            given.add(j)
        self._pool = [e for j, e in enumerate(pool) if j not in given]

    def oldest_waiting(self) -> int:
        """Steps the oldest errand of the pool has waited (0 without a pool)."""
        return max((self.t - t for _, _, t in self._pool), default=0)

    def goals(self) -> np.ndarray:
        """Each robot's first revealed errand location (-1: none)."""
        return np.array([q[0][1] if q else -1 for q in self.assigned], np.int64)

    def _next(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cols = self.inst.cols
        moves = np.array([1, cols, -1, -cols], np.int64)
        fwd = actions == 0
        loc = self.loc + np.where(fwd, moves[self.head], 0)
        head = self.head.copy()
        head[actions == 1] = (head[actions == 1] + 1) % 4
        head[actions == 2] = (head[actions == 2] + 3) % 4
        return loc, head

    def check(self, actions: np.ndarray) -> str | None:
        """Why the joint action is invalid, or None."""
        inst = self.inst
        if len(actions) != self.n or not np.isin(actions, (0, 1, 2, 3)).all():
            return "incorrect vector size or action"
        loc, _ = self._next(actions)
        cols = inst.cols
        off = (loc < 0) | (loc >= inst.blocked.size)
        jump = (np.abs(loc // cols - self.loc // cols)
                + np.abs(loc % cols - self.loc % cols)) > 1
        bad = np.flatnonzero(off | jump)
        if len(bad):
            return f"unallowed move: robot {int(bad[0])}"
        bad = np.flatnonzero(inst.blocked.ravel()[loc])
        if len(bad):
            return f"unallowed move: robot {int(bad[0])} into an obstacle"
        uniq, counts = np.unique(loc, return_counts=True)
        if (counts > 1).any():
            return f"vertex conflict at location {int(uniq[counts > 1][0])}"
        size = inst.blocked.size
        moved = loc != self.loc
        edges = self.loc[moved] * size + loc[moved]
        back = loc[moved] * size + self.loc[moved]
        if np.isin(edges, back).any():
            return "edge conflict (a swap)"
        return None

    def step(self, actions: np.ndarray | None) -> int:
        """Apply the planner's actions (None: it was late); returns errands finished."""
        self.t += 1
        self.costs += np.array([bool(q) for q in self.assigned], np.int64)
        if actions is None:
            self.late_steps += 1
            self.all_valid = False
            self.planned.append("T")
            actions = np.full(self.n, 3, np.int64)
        else:
            actions = np.asarray(actions, np.int64)
            self.planned.append(None)
            why = self.check(actions)
            if why is not None:
                self.invalid_steps += 1
                self.all_valid = False
                self.errors.append([-1, -1, self.t, why])
                actions = np.full(self.n, 3, np.int64)
        self.applied.append(actions.astype(np.int8))
        self.loc, self.head = self._next(actions)
        done = 0
        for k in np.flatnonzero(self.goals() == self.loc):
            tid, _ = self.assigned[k].popleft()
            self.events[k].append([tid, self.t, "finished"])
            done += 1
        self.finished += done
        self.finished_per_step.append(done)
        self._reveal()
        return done

    def output(self) -> dict:
        """The start-kit's output JSON for this run; ``Planner Paths`` (what the referee
        replays) holds the actions applied, ``plannerPaths`` the planner's (``T``: late)."""
        inst = self.inst
        applied = np.stack(self.applied, 1) if self.applied else np.zeros((self.n, 0), int)
        actual = [",".join(ACTION_CHARS[a] for a in row) for row in applied]
        planner = [",".join("T" if self.planned[t] == "T" else ACTION_CHARS[applied[k, t]]
                            for t in range(applied.shape[1])) for k in range(self.n)]
        return {"actionModel": "MAPF_T", "AllValid": "Yes" if self.all_valid else "No",
                "teamSize": self.n,
                "start": [[int(s) // inst.cols, int(s) % inst.cols, "E"] for s in inst.starts],
                "numTaskFinished": self.finished, "sumOfCost": int(self.costs.sum()),
                "makespan": int(self.costs.max()) if self.n else 0,
                "actualPaths": actual, "plannerPaths": planner, "Planner Paths": actual,
                "plannerTimes": self.planner_times,
                "errors": self.errors, "events": self.events, "tasks": self.tasks_log}


def per_250(finished_per_step: list[int]) -> list[int]:
    """Errands finished in each 250 steps (a fleet that jams shows it as a falling row)."""
    a = np.asarray(finished_per_step, np.int64)
    return np.add.reduceat(a, np.arange(0, len(a), 250)).tolist() if len(a) else []
