"""The League of Robot Runners simulator (planner_bench.lorr) on hand-made cases: its rules
are the 2023 start-kit's, and bad instances get a clear error."""
import json

import numpy as np
import pytest

from planner_bench.lorr import InstanceError, Simulation, load_instance

F, R, C, W = 0, 1, 2, 3


def write_instance(d, rows, starts, tasks, team=None, strategy="roundrobin", reveal=1):
    """An instance in the start-kit's files (locations are row * cols + col)."""
    (d / "m.map").write_text("type octile\nheight %d\nwidth %d\nmap\n%s\n"
                             % (len(rows), len(rows[0]), "\n".join(rows)))
    (d / "a.agents").write_text(f"{len(starts)}\n" + "".join(f"{s}\n" for s in starts))
    (d / "t.tasks").write_text(f"{len(tasks)}\n" + "".join(f"{t}\n" for t in tasks))
    spec = {"mapFile": "m.map", "agentFile": "a.agents", "taskFile": "t.tasks",
            "teamSize": len(starts) if team is None else team, "numTasksReveal": reveal,
            "taskAssignmentStrategy": strategy}
    (d / "i.json").write_text(json.dumps(spec))
    return d / "i.json"


ROWS = ["....", ".@..", "...."]        # 3 rows, 4 columns; location 5 is blocked


def sim_of(tmp_path, starts, tasks=(11,), **kw):
    return Simulation(load_instance(write_instance(tmp_path, ROWS, starts, list(tasks), **kw)))


def test_forward_and_rotations_follow_the_headings(tmp_path):
    s = sim_of(tmp_path, [0])
    s.step(np.array([F]))                  # east: 0 -> 1
    assert s.loc.tolist() == [1] and s.head.tolist() == [0]
    s.step(np.array([R]))                  # clockwise: south
    s.step(np.array([F]))                  # 1 -> 5 is the obstacle: the step is invalid
    assert s.loc.tolist() == [1] and not s.all_valid and s.invalid_steps == 1
    s.step(np.array([C]))
    s.step(np.array([C]))                  # counter-clockwise twice: north
    assert s.head.tolist() == [3]
    s.step(np.array([F]))                  # off the map's top edge
    assert s.loc.tolist() == [1] and s.invalid_steps == 2


def test_a_forward_move_off_a_rows_end_is_invalid(tmp_path):
    s = sim_of(tmp_path, [3])              # the end of row 0, facing east
    s.step(np.array([F]))                  # 3 + 1 = 4 would wrap to row 1
    assert s.loc.tolist() == [3] and s.invalid_steps == 1


def test_vertex_and_swap_conflicts_make_everyone_wait(tmp_path):
    s = sim_of(tmp_path, [0, 2])           # both face east; 0 -> 1 and 2 stays
    s.step(np.array([R, R]))
    s.step(np.array([R, R]))               # both face west now
    s.step(np.array([C, C]))
    s.step(np.array([C, C]))               # east again
    s.step(np.array([F, W]))               # 0 -> 1, next to 2
    assert s.loc.tolist() == [1, 2] and s.all_valid
    s.step(np.array([F, W]))               # 1 -> 2, where robot 1 waits: vertex conflict
    assert s.loc.tolist() == [1, 2] and s.invalid_steps == 1
    s.step(np.array([W, R]))
    s.step(np.array([W, R]))               # robot 1 faces west
    s.step(np.array([F, F]))               # 1 <-> 2: a swap
    assert s.loc.tolist() == [1, 2] and s.invalid_steps == 2
    s.step(np.array([F, W]))               # following into a cell being left is fine:
    assert s.invalid_steps == 3            # (here 2 stays, so it is a vertex conflict)


def test_following_a_robot_that_leaves_is_legal(tmp_path):
    s = sim_of(tmp_path, [0, 1])           # a train facing east
    s.step(np.array([F, F]))
    assert s.loc.tolist() == [1, 2] and s.all_valid


def test_a_late_step_makes_every_robot_wait(tmp_path):
    s = sim_of(tmp_path, [0, 2])
    s.step(None)
    assert s.loc.tolist() == [0, 2] and s.late_steps == 1 and not s.all_valid
    out = s.output()
    assert out["plannerPaths"] == ["T", "T"] and out["Planner Paths"] == ["W", "W"]


def test_errands_finish_on_arrival_and_roundrobin_deals_them(tmp_path):
    s = sim_of(tmp_path, [0, 3], tasks=(1, 2, 7, 8))
    assert s.goals().tolist() == [1, 2]    # robot k's i-th errand: task i * team + k
    s.step(np.array([F, W]))               # robot 0 reaches 1
    assert s.finished == 1 and s.goals().tolist() == [7, 2]
    assert s.output()["events"][0] == [[0, 0, "assigned"], [0, 1, "finished"],
                                       [2, 1, "assigned"]]


def test_greedy_gives_the_next_task_of_the_file(tmp_path):
    s = sim_of(tmp_path, [0, 3], tasks=(1, 2, 7), strategy="greedy")
    s.step(np.array([F, W]))
    assert s.goals().tolist() == [7, 2]
    s.step(np.array([W, W]))               # no task is left for the next one
    assert s.goals().tolist() == [7, 2] and len(s._queue) == 0


@pytest.mark.parametrize("case, message", [
    ("robot_on_obstacle", "robot 0 is on an obstacle"),
    ("task_on_obstacle", "task 1 is on an obstacle"),
    ("missing_file", "cannot read"),
    ("team_too_large", "fewer than teamSize 3"),
])
def test_bad_instances_are_refused_with_the_reason(tmp_path, case, message):
    starts, tasks, team = [0, 2], [1, 5], None
    if case == "robot_on_obstacle":
        starts, tasks = [5, 2], [1, 2]
    if case == "team_too_large":
        tasks, team = [1, 2], 3
    if case != "task_on_obstacle" and case != "robot_on_obstacle":
        tasks = [1, 2]
    path = write_instance(tmp_path, ROWS, starts, tasks, team=team)
    if case == "missing_file":
        (tmp_path / "t.tasks").unlink()
    with pytest.raises(InstanceError, match=message):
        load_instance(path)


def test_the_referee_agrees_with_our_count(tmp_path):
    """With the start-kit referee (``LORR_REFEREE``: a binary built by
    ../shared/lorr/build-referee.sh), a run of a small instance replays to our count."""
    import os
    binary = os.environ.get("LORR_REFEREE")
    if not binary or not os.path.isfile(binary):
        pytest.skip("LORR_REFEREE is not set to a built start-kit referee (bench-time only)")
    from planner_bench.lifelong import referee, simulate
    rng = np.random.default_rng(5)
    rows = ["".join("@" if v else "." for v in r) for r in rng.random((12, 12)) < 0.15]
    free = [k for k in range(144) if rows[k // 12][k % 12] == "."]
    starts = [int(v) for v in rng.choice(free, 10, replace=False)]
    tasks = [int(v) for v in rng.choice(free, 300)]
    path = write_instance(tmp_path, rows, starts, tasks)
    sim, _ = simulate(load_instance(path), 100, 1000.0)
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(sim.output()))
    ref = referee(binary, path, plan, 100)
    assert ref == {"AllValid": "Yes", "numTaskFinished": sim.finished}, ref


def test_a_pool_assigner_gives_each_short_robot_one_errand(tmp_path):
    """With an assigner, robots short of errands get them from the pool of the file's next
    tasks, all at once; errands given leave the pool."""
    calls = []

    def assigner(robots, locs, pool, ages):
        calls.append((list(robots), pool.tolist(), ages.tolist()))
        return [(r, len(pool) - 1 - r) for r in range(len(robots))]
    s = Simulation(load_instance(write_instance(tmp_path, ROWS, [0, 3], [1, 2, 7, 8])),
                   assigner=assigner)
    assert calls[0] == ([0, 1], [1, 2], [0, 0])
    assert s.goals().tolist() == [2, 1]
    assert s._pool == []


@pytest.mark.slow
@pytest.mark.parametrize("vda", [False, True])
def test_an_instance_driven_through_a_session_over_http_and_in_process(tmp_path, vda):
    """``planner bench lifelong --service``'s driver against a real server: every joint
    action the service answered is valid by the LoRR rules, errands get done, and the
    session's own count is the driver's; with ``vda`` the robots report VDA 5050 state
    messages built from the order updates they were sent. The same driver through the
    library's FleetSession in this process (``--session``), with a fixed number of
    rollouts, answers every action exactly as the server did: one session, one protocol."""
    from planner_bench.lifelong_service import drive
    from tests.helpers.server import running_server
    rng = np.random.default_rng(9)
    rows = ["".join("@" if v else "." for v in r) for r in rng.random((10, 14)) < 0.12]
    free = [k for k in range(140) if rows[k // 14][k % 14] == "."]
    starts = [int(v) for v in rng.choice(free, 12, replace=False)]
    tasks = [int(v) for v in rng.choice(free, 200)]
    inst = load_instance(write_instance(tmp_path, rows, starts, tasks))
    with running_server(tmp_path / "data", warm_up="false") as (base, _):
        sim, served = drive(inst, 60, 3000.0, [base], window=3, vda=vda, rollouts=3)
    assert sim.invalid_steps == 0 and sim.all_valid == (served["late_steps"] == 0)
    assert served["errands"] >= 10 and served["session_errands_done"] == served["errands"]
    _, local = drive(inst, 60, 3000.0, None, window=3, vda=vda, rollouts=3)
    assert local["late_steps"] == served["late_steps"] == 0
    assert local["errands"] == served["errands"]
    assert local["actions_sha256"] == served["actions_sha256"]


def test_a_folder_of_instances_gives_one_table(tmp_path):
    """``planner bench lifelong --instances DIR``: every instance JSON of the folder run,
    one row each in OUT/table.md, and the planner's options in each summary."""
    from planner_cli import main
    rng = np.random.default_rng(8)
    rows = ["".join("@" if v else "." for v in r) for r in rng.random((10, 10)) < 0.15]
    free = [k for k in range(100) if rows[k // 10][k % 10] == "."]
    folder = tmp_path / "instances"
    folder.mkdir()
    path = write_instance(folder, rows, [int(v) for v in rng.choice(free, 8, replace=False)],
                          [int(v) for v in rng.choice(free, 200)])
    spec = json.loads(path.read_text())
    (folder / "other.json").write_text(json.dumps({**spec, "teamSize": 4}))
    out = tmp_path / "out"
    assert main(["bench", "lifelong", "--instances", str(folder), "--steps", "30",
                 "--step-ms", "1000", "--depth", "3", "--rollouts", "2",
                 "--out", str(out)]) == 0
    runs = json.loads((out / "summary.json").read_text())
    # 8 and 4 robots on 85 free cells: sparse, so LNS over paths and no guidance
    assert set(runs) == {"i-none-depth3-rollouts2", "other-none-depth3-rollouts2"}
    assert [runs[k]["robots"] for k in sorted(runs)] == [8, 4]
    assert all(r["planner"] == "operations" and r["all_valid"] for r in runs.values())
    table = (out / "table.md").read_text().splitlines()
    assert len(table) == 4 and table[2].startswith("| i-none-depth3-rollouts2 | 8 | 30 |")
