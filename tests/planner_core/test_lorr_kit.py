"""The entry for the LoRR 2026 start-kit, run by a stand-in of the kit written from its
code (tests/helpers/fake_lorr_kit.py; CI does not build the kit): the kit's schedule rules
and staged-action validation hold, no two robots ever hold one cell under random delays,
tasks get finished, and ``planner lorr entry`` writes files that load our classes."""
import importlib.util
import sys

import numpy as np
import pytest

from planner_core import lorr_kit
from tests.helpers.fake_lorr_kit import Kit, mapf_module
from tests.helpers.grids import random_grid


@pytest.fixture(autouse=True)
def fresh_site(monkeypatch):
    """Each run its own :class:`lorr_kit.Site` (one per process in the kit), and a
    scheduler that waits for the kit's ticks however slow a loaded machine runs them."""
    monkeypatch.setattr(lorr_kit, "_site", None)
    monkeypatch.setattr(lorr_kit, "WAIT_SHARE", 10.0)
    monkeypatch.setitem(sys.modules, "MAPF", mapf_module())


def instance(seed, robots, side=16):
    rng = np.random.default_rng(seed)
    blocked = random_grid(rng, side, side, 0.12)
    free = np.flatnonzero(~blocked.ravel())
    starts = rng.choice(free, robots, replace=False)
    tasks = [rng.choice(free, rng.integers(2, 4), replace=False).tolist()
             for _ in range(200)]
    return blocked, starts, tasks


@pytest.mark.parametrize("seed,p_delay", [(0, 0.0), (1, 0.05), (2, 0.05)])
def test_the_entry_keeps_the_kits_rules_and_finishes_tasks(seed, p_delay):
    blocked, starts, tasks = instance(seed, 20)
    kit = Kit(blocked, starts, tasks, p_delay=p_delay, seed=seed).run(
        lorr_kit.KitPlanner(), lorr_kit.KitScheduler(), lorr_kit.KitExecutor(), 300)
    assert kit.schedule_errors == []
    assert kit.prefix_errors == 0
    assert kit.overlaps == 0
    assert kit.finished >= 3


class _LateScheduler(lorr_kit.KitScheduler):
    """A scheduler that answers 50 ms after it looked: the kit's ticks run meanwhile."""

    def plan(self, time_limit):
        import time
        out = super().plan(time_limit)
        time.sleep(0.05)
        return out


def schedule_errors(monkeypatch):
    errors = 0
    for seed in range(3):
        monkeypatch.setattr(lorr_kit, "_site", None)
        blocked, starts, tasks = instance(seed, 20)
        kit = Kit(blocked, starts, tasks, seed=seed).run(
            lorr_kit.KitPlanner(), _LateScheduler(), lorr_kit.KitExecutor(), 200)
        errors += len(kit.schedule_errors)
    return errors


def test_the_scheduler_never_names_a_task_finished_while_the_kit_ticked(monkeypatch):
    assert schedule_errors(monkeypatch) == 0


def test_without_waiting_for_the_ticks_it_would(monkeypatch):
    monkeypatch.setattr(lorr_kit, "WAIT_SHARE", 0.0)
    monkeypatch.setattr(lorr_kit.Site, "last_tick", lambda self: False)
    assert schedule_errors(monkeypatch) > 0


def test_planner_lorr_entry_writes_files_that_load_our_classes(tmp_path):
    paths = lorr_kit.write_entry(tmp_path)
    assert [p.relative_to(tmp_path).as_posix() for p in paths] == [
        "python/user_planner/pyMAPFPlanner.py", "python/user_scheduler/pyTaskScheduler.py",
        "python/user_executor/pyExecutor.py"]
    for path, (_, module, cls) in zip(paths, lorr_kit.ENTRY_FILES):
        spec = importlib.util.spec_from_file_location(module, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        assert getattr(mod, module) is getattr(lorr_kit, cls)


def test_where_tables_for_every_robot_do_not_fit_only_as_many_have_tasks(monkeypatch):
    blocked, starts, tasks = instance(3, 20)
    free = int((~blocked).sum())
    monkeypatch.setattr(lorr_kit, "TABLE_BYTES", 6 * free * 2)   # 6 cell tables, uint16
    busy = []
    original = lorr_kit.Site.propose

    def propose(self, task, errands):
        busy.append(int((task >= 0).sum()))
        original(self, task, errands)

    monkeypatch.setattr(lorr_kit.Site, "propose", propose)
    kit = Kit(blocked, starts, tasks, p_delay=0.02, seed=3).run(
        lorr_kit.KitPlanner(), lorr_kit.KitScheduler(), lorr_kit.KitExecutor(), 300)
    assert lorr_kit._site.active == 6 and not lorr_kit._site.operations
    assert max(busy) == 6
    assert kit.schedule_errors == [] and kit.prefix_errors == 0 and kit.overlaps == 0
    assert kit.finished >= 3
