"""Fleet sessions that follow (``follow=True``): robots held at random while a dispatcher
steps every few ticks and asks for GO at every tick, checked by this file's own rules (a
moving robot holds the cell it leaves and the one it enters for the tick; no two robots
may hold one cell), with the state stored and read back between calls as a store would;
the progress protocol; errands along the cells passed; a map edit that cuts staged
moves; and two processes that answer alike."""
import hashlib

import numpy as np
import orjson
import pytest

from planner_core import Grid
from planner_core.budget import Deadline
from planner_core.errors import InvalidRequest, ObservationConflict
from planner_core.fleet.lifelong import SessionPlanners
from planner_core.fleet.session import FleetSession, Observation
from planner_client import FollowExecutor
from tests.helpers.grids import random_grid

AHEAD = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}
OMNI = {"east": (1, 0), "south": (0, 1), "west": (-1, 0), "north": (0, -1)}


class E:
    def __init__(self, eid, cells, robot=None):
        self.id, self.cells, self.priority, self.robot = eid, cells, 0.0, robot


class Maps:
    """A map source whose one map may be edited (a new version)."""

    def __init__(self, blocked):
        self.blocked, self.version = np.array(blocked, bool), 1

    def resolve(self, ref):
        return Grid(self.blocked.copy()), f"m@{self.version}"

    def edit(self, x, y):
        self.blocked[y, x] = True
        self.version += 1


class Store:
    """The session's state and executor as bytes, read and written around every call,
    each call served by one of ``processes`` (each with its own planners)."""

    def __init__(self, s, processes=1):
        self.parts = (s.dumps(), s.execution.dumps())
        self.planners = [SessionPlanners() for _ in range(processes)]
        self.calls = 0

    def call(self, fn):
        s = FleetSession.loads(*self.parts)
        planners = self.planners[self.calls % len(self.planners)]
        self.calls += 1
        out = fn(s, planners)
        self.parts = (s.dumps(), s.execution.dumps())
        return out


def _place(rng, blocked, n):
    free = np.argwhere(~blocked)
    return [(int(c[1]), int(c[0])) for c in free[rng.choice(len(free), n, replace=False)]]


def simulate(seed, *, model="rotation", robots=16, ticks=240, step_every=2, p_hold=0.05,
             most=10, processes=1, ignore_go=False):
    """Robots on a random map with two-cell errands: a step every ``step_every`` ticks
    (the window as long), a progress call every tick, an action a tick, each robot held
    for 1 to ``most`` ticks with chance ``p_hold`` a tick. Returns (overlaps, errands
    finished, a digest of every answer but its planning time). The client's executor, fed
    the step answers and the same counts, answers every tick as the progress call does."""
    rng = np.random.default_rng(seed)
    blocked = random_grid(rng, 12, 12, 0.15)
    maps = Maps(blocked)
    cells = _place(rng, blocked, robots)
    heads = [0] * robots
    ids = [f"r{k}" for k in range(robots)]
    s = FleetSession.create(maps, "m", [Observation(i, {"x": x, "y": y}, heading=0)
                                        for i, (x, y) in zip(ids, cells)],
                            model=model, window=step_every, rollouts=2, follow=True)
    store = Store(s, processes)
    pairs = _place(rng, blocked, 60)
    store.call(lambda s, p: s.add_errands(
        [E(f"e{k}", [{"x": a[0], "y": a[1]}, {"x": b[0], "y": b[1]}])
         for k, (a, b) in enumerate(zip(pairs[:30], pairs[30:]))], maps, p))
    done = {i: 0 for i in ids}
    held = np.zeros(robots, int)
    digest = hashlib.sha256()
    overlaps = finished = 0
    staged = {i: (0, []) for i in ids}
    local = FollowExecutor()
    for t in range(ticks):
        if t % step_every == 0:
            store.call(lambda s, p: s.progress(done, maps, p))
            answer = store.call(lambda s, p: s.step(t // step_every, None,
                                                    Deadline.after_ms(30_000), maps, p))
            a = orjson.loads(answer)
            digest.update(orjson.dumps([a["robots"], a["finished"], a["assigned"]]))
            finished += len(a["finished"])
            staged = {r["id"]: (r["first"], r["actions"]) for r in a["robots"]}
            local.take(a)
        go = store.call(lambda s, p: s.progress(done, maps, p))
        local.report(done)
        assert local.go() == {r["id"]: r["go"] for r in go["robots"]}
        digest.update(orjson.dumps(go))
        held = np.maximum(held - 1, 0)
        new = (held == 0) & (rng.random(robots) < p_hold)
        held[new] = rng.integers(1, most + 1, new.sum())
        holding = {}
        for k, (r, i) in enumerate(zip(go["robots"], ids)):
            first, acts = staged[i]
            todo = acts[done[i] - first:] if done[i] >= first else []
            x, y = cells[k]
            holding[x, y] = holding.get((x, y), 0) + 1
            if not todo or held[k] or not (r["go"] or ignore_go):
                continue
            a = todo[0]
            if a in ("F",) or a in OMNI:
                dx, dy = AHEAD[heads[k]] if a == "F" else OMNI[a]
                x, y = x + dx, y + dy
                assert 0 <= x < 12 and 0 <= y < 12 and not blocked[y, x]
                holding[x, y] = holding.get((x, y), 0) + 1
                cells[k] = (x, y)
            elif a in ("R", "C"):
                heads[k] = (heads[k] + (1 if a == "R" else 3)) % 4
            done[i] += 1
        overlaps += sum(c - 1 for c in holding.values() if c > 1)
        if ignore_go and overlaps:
            break
    return overlaps, finished, digest.hexdigest()


@pytest.mark.parametrize("model", ["rotation", "omni"])
@pytest.mark.parametrize("seed", [0, 1])
def test_held_robots_never_overlap_and_errands_get_done(seed, model):
    overlaps, finished, _ = simulate(seed, model=model)
    assert overlaps == 0
    assert finished >= 5


def test_robots_that_ignore_stop_collide_so_the_checker_can_fail():
    assert any(simulate(seed, ignore_go=True, p_hold=0.15)[0] > 0 for seed in range(3))


def test_two_processes_answer_as_one():
    one = simulate(3, ticks=80, processes=1)
    two = simulate(3, ticks=80, processes=2)
    assert one == two


def _small(follow=True, **kw):
    maps = Maps(np.zeros((3, 8), bool))
    s = FleetSession.create(maps, "m", [Observation("a", {"x": 0, "y": 1}, heading=0),
                                        Observation("b", {"x": 1, "y": 1}, heading=0)],
                            follow=follow, rollouts=2, **kw)
    return s, maps, SessionPlanners()


def test_progress_is_idempotent_and_refuses_what_cannot_be():
    s, maps, p = _small()
    s.add_errands([E("e", [{"x": 6, "y": 1}], robot="b")], maps, p)
    first = orjson.loads(s.step(0, None, Deadline.after_ms(30_000), maps, p))
    given = {r["id"]: len(r["actions"]) for r in first["robots"]}
    assert given["b"] >= 1 and all(r["first"] == 0 for r in first["robots"])
    go = s.progress({}, maps, p)
    assert go == s.progress({}, maps, p)            # asking again changes nothing
    assert go["step"] == 0
    b = next(r for r in go["robots"] if r["id"] == "b")
    assert b["go"] and b["action"] == "F" and b["done"] == 0
    after = s.progress({"b": 1}, maps, p)
    assert after == s.progress({"b": 1}, maps, p)   # a retry is harmless
    assert after == s.progress({"b": 0}, maps, p)   # a late, lower count too
    assert next(r for r in after["robots"] if r["id"] == "b")["done"] == 1
    with pytest.raises(ObservationConflict) as e:
        s.progress({"b": 99}, maps, p)
    assert e.value.details["reason"] == "progress" and e.value.details["robots"] == ["b"]
    with pytest.raises(ObservationConflict) as e:
        s.progress({"z": 1}, maps, p)
    assert e.value.details["unknown"] == ["z"]
    lockstep, maps2, p2 = _small(follow=False)
    with pytest.raises(InvalidRequest):
        lockstep.progress({}, maps2, p2)
    with pytest.raises(InvalidRequest):             # a lockstep step reports the robots
        lockstep.step(0, None, Deadline.after_ms(1000), maps2, p2)


def test_a_robot_observed_off_its_staged_actions_is_refused_and_nothing_changes():
    s, maps, p = _small()
    s.add_errands([E("e", [{"x": 6, "y": 1}], robot="b")], maps, p)
    s.step(0, None, Deadline.after_ms(30_000), maps, p)
    before = s.dumps(), s.execution.dumps()
    ok = [Observation("a", {"x": 0, "y": 1}, heading=0),
          Observation("b", {"x": 2, "y": 1}, heading=0)]     # b is doing its first F
    off = [Observation("a", {"x": 0, "y": 1}, heading=0),
           Observation("b", {"x": 4, "y": 1}, heading=0)]
    with pytest.raises(ObservationConflict) as e:
        s.step(1, off, Deadline.after_ms(30_000), maps, p)
    assert e.value.details == {"robots": ["b"], "reason": "off_plan"}
    assert (s.dumps(), s.execution.dumps()) == before
    assert orjson.loads(s.step(1, ok, Deadline.after_ms(30_000), maps, p))["step"] == 1


def test_an_errand_is_done_when_progress_passes_its_cells_not_when_they_are_staged():
    s, maps, p = _small()
    s.add_errands([E("e", [{"x": 3, "y": 1}, {"x": 5, "y": 1}], robot="b")], maps, p)
    done, t, finished_at = {"a": 0, "b": 0}, 0, None
    staged_far = None
    for t in range(12):
        a = orjson.loads(s.step(t, None, Deadline.after_ms(30_000), maps, p))
        if a["finished"]:
            finished_at = (t, done["b"])
            break
        b = next(r for r in a["robots"] if r["id"] == "b")
        if staged_far is None and b["first"] + len(b["actions"]) >= 4:
            staged_far = t                 # its staged actions reach (5, 1) by now
        for r in s.progress(done, maps, p)["robots"]:
            if r["go"] and r["id"] == "b" and t % 2 == 0:   # b moves every other step
                done["b"] += 1
    assert finished_at is not None, "the errand was never done"
    t_done, moves = finished_at
    assert moves >= 4                  # b went through (3, 1) and reached (5, 1) first
    assert staged_far is not None and staged_far < t_done
    assert s.counts()["done"] == 1


def test_a_map_edit_cuts_staged_moves_into_the_cells_it_blocks():
    maps = Maps(np.zeros((1, 10), bool))
    s = FleetSession.create(maps, "m", [Observation("a", {"x": 0, "y": 0}, heading=0)],
                            follow=True, rollouts=1, window=4)
    p = SessionPlanners()
    s.add_errands([E("e", [{"x": 9, "y": 0}])], maps, p)
    a = orjson.loads(s.step(0, None, Deadline.after_ms(30_000), maps, p))
    assert a["robots"][0]["actions"][:3] == ["F", "F", "F"]
    maps.edit(2, 0)                    # the cell its second move enters
    s.progress({}, maps, p)
    a = orjson.loads(s.step(1, None, Deadline.after_ms(30_000), maps, p))
    assert a["robots"][0]["actions"] == ["F"]      # the first may be under way: kept
    assert a["map_version"] == "m@2"
    assert s.kept == []                # (1, 0) is free, nothing needed keeping


def test_a_map_edit_never_takes_back_a_released_vda5050_node():
    maps = Maps(np.zeros((1, 10), bool))
    grid = maps.resolve("m")[0]
    grid.resolution = 1.0
    maps.resolve = lambda ref, g=maps: (Grid(g.blocked.copy(), resolution=1.0),
                                        f"m@{g.version}")
    s = FleetSession.create(maps, "m", [Observation("a", {"x": 0, "y": 0}, heading=0)],
                            follow=True, rollouts=1, window=4,
                            vda={"manufacturer": "acme", "version": "2.0.0"})
    p = SessionPlanners()
    s.add_errands([E("e", [{"x": 9, "y": 0}])], maps, p)
    a = orjson.loads(s.step(0, None, Deadline.after_ms(30_000), maps, p))
    nodes = a["orders"][0]["order"]["nodes"]
    released = [n for n in nodes if n["released"]]
    assert len(released) >= 3                       # nobody ahead: several nodes at once
    maps.edit(2, 0)                                 # the cell its second move enters
    a = orjson.loads(s.step(1, None, Deadline.after_ms(30_000), maps, p))
    order = a["orders"][0]["order"]
    assert order["nodes"][0]["nodeId"] == released[-1]["nodeId"]    # stitched at the base
    assert len(a["robots"][0]["actions"]) >= len(released) - 1      # nothing released cut
    assert [2, 0] in s.kept                         # a released move's cell stays free
