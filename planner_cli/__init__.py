"""The ``planner`` command: ``plan``, ``warm`` and ``lorr entry`` (the library), ``bench``
(``planner_bench``), ``serve`` (the service, ``app``). Each imports what it needs only when it runs, so ``planner plan``
works with the library alone, and ``planner serve`` says what to install when the web
stack is missing."""
from __future__ import annotations

import argparse
import functools
import json
import sys


def _point(text: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y, got {text!r}") from None
    return x, y


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got "
                                         f"{text!r}") from None


def _depth(text: str) -> int | str:
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected auto or a whole number, got "
                                         f"{text!r}") from None


def _gib(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not 0.0 < value < 1024.0:
        raise argparse.ArgumentTypeError(f"expected GiB above 0 and below 1024, got "
                                         f"{text!r}")
    return value


def _json_object(text: str) -> dict:
    try:
        v = json.loads(text)
    except (ValueError, RecursionError) as e:
        raise argparse.ArgumentTypeError(f"not JSON: {e}") from None
    if not isinstance(v, dict):
        raise argparse.ArgumentTypeError("options must be a JSON object")
    return v


def _error(e, as_json: bool) -> int:
    err = {"error": {"code": e.code, "message": e.message, "details": e.details}}
    print(json.dumps(err) if as_json else f"error {e.code}: {e.message}", file=sys.stderr)
    return 2


def cmd_plan(args) -> int:
    from planner_core import PlanningError, plan
    from planner_core.answers import plan_json
    from planner_core.formats import load_map_file
    try:
        grid = load_map_file(args.mapfile)
        if args.resolution is not None or args.origin is not None:
            origin = args.origin or (*grid.origin, grid.yaw)
            grid = grid.with_frame(resolution=args.resolution, origin=origin[:2],
                                   yaw=origin[2] if len(origin) > 2 else 0.0)
        res = plan(grid, args.start, args.goal, args.algorithm,
                   expanded_mask=bool(args.overlay), **args.options)
    except PlanningError as e:
        return _error(e, args.json)
    if args.overlay:
        from planner_core.render import render_overlay
        with open(args.overlay, "wb") as f:
            f.write(render_overlay(grid, [res]))
    m = res.metrics
    if args.json:
        print(json.dumps(plan_json(res, grid)))
    else:
        print(f"{res.algorithm}: length {m.length:.3f} cells (grid path {m.grid_path_length:.3f}), "
              f"{m.waypoints} waypoints, {m.turns_ge_45} turns >= 45 deg, "
              f"{m.expanded_nodes} expanded, {m.planning_time_ms:.2f} ms")
        print(" ".join(f"{x},{y}" for x, y in res.path))
    return 0


def cmd_warm(args) -> int:
    """Compile every kernel group into numba's cache (a fresh install's first start then
    loads them in seconds)."""
    import time
    from planner_core import warm
    t0 = time.perf_counter()
    try:
        warm(args.groups or None, lambda group, seconds: print(f"{group}: {seconds:.1f} s",
                                                               flush=True))
    except ValueError as e:
        print(f"planner warm: {e}", file=sys.stderr)
        return 2
    print(f"kernels warm in {time.perf_counter() - t0:.1f} s")
    return 0


def cmd_lorr_entry(args) -> int:
    from planner_core.lorr_kit import write_entry
    for path in write_entry(args.dir):
        print(path)
    print(f"run the kit from {args.dir} with --plannerPython true --schedulerPython true "
          "--executorPython true, PYTHONPATH naming this installation's site-packages")
    return 0


def _extra(module: str, name: str, extra: str, command: str):
    """``module.name``, or None after saying which extra to install when it is missing."""
    try:
        return getattr(__import__(module, fromlist=[name]), name)
    except ImportError as e:
        print(f"planner {command} needs the {extra} extra ({e.name} is missing): "
              f"pip install -e '.[{extra}]'", file=sys.stderr)
        return None


def cmd_bench(args) -> int:
    run_bench = _extra("planner_bench", "run_bench", "bench", "bench")
    return 2 if run_bench is None else run_bench(args)


def cmd_serve(args) -> int:
    serve = _extra("app.server", "serve", "service", "serve")
    return 2 if serve is None else serve(host=args.host, port=args.port, workers=args.workers)


class _Defaults(argparse.ArgumentDefaultsHelpFormatter):
    """Help that shows an option's default, when it has one worth saying."""

    def _get_help_string(self, action):
        if action.default in (None, False, [], {}) or action.default is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="planner", description=__doc__.replace("``", ""))
    sub = p.add_subparsers(dest="command", required=True)
    sub_parser = functools.partial(sub.add_parser,
                                   formatter_class=_Defaults)

    pl = sub_parser("plan", help="plan one path on a map file (.map, .png, .pgm, .yaml)")
    pl.add_argument("mapfile", help="the map: a MovingAI .map, a PNG or PGM image, or a ROS "
                                    "map YAML beside its image")
    pl.add_argument("--start", type=_point, required=True, help="X,Y (column,row)")
    pl.add_argument("--goal", type=_point, required=True, help="X,Y (column,row)")
    pl.add_argument("--algorithm", default="adaptive_astar",
                    help="adaptive_astar, astar, dijkstra, bidirectional_astar, "
                         "weighted_astar, jps, jps_plus or theta_star")
    pl.add_argument("--options", type=_json_object, default={},
                    help='JSON object, e.g. \'{"connectivity": 4}\'')
    pl.add_argument("--resolution", type=float, default=None,
                    help="m/cell, for an image without its YAML")
    pl.add_argument("--origin", type=_floats, default=None,
                    help="X,Y[,YAW]: world pose (m) of the map's lower-left corner")
    pl.add_argument("--json", action="store_true", help="print the answer as the API does")
    pl.add_argument("--overlay", help="write the overlay PNG here (the path in blue, the "
                    "expanded cells shaded)")
    pl.set_defaults(func=cmd_plan)

    b = sub_parser("bench", help="benchmarks: paper tables, peer comparison, service load")
    b.add_argument("suite", choices=["paper", "peers", "service", "load", "fleet", "maps",
                                     "budgets", "startup", "cache", "lifelong",
                                     "lorr2026", "delays"],
                   help="fleet: multi-robot solvers (LACAM3_BIN: a LaCAM3 binary to run "
                        "beside them)")
    b.add_argument("--out", default="bench-out", help="directory for results.json and figures")
    b.add_argument("--movingai", default=None,
                   help="MovingAI maps directory (default ../shared/movingai)")
    b.add_argument("--queries", type=int, default=None, help="queries per map")
    b.add_argument("--quick", action="store_true", help="a small setting (CI)")
    b.add_argument("--seconds", type=float, default=None,
                   help="load: how long the clients run (default 30, --quick 8)")
    b.add_argument("--figures", default=None,
                   help="paper: directory for the figures (default OUT/figures)")
    b.add_argument("instance", nargs="?", default=None,
                   help="lifelong, lorr2026, delays: a League of Robot Runners instance JSON")
    b.add_argument("--steps", type=int, default=None,
                   help="lifelong: time steps (default the instance's simulation time)")
    b.add_argument("--step-ms", type=float, default=1000.0,
                   help="lifelong: wall budget of a step, ms (default 1000)")
    b.add_argument("--assigner", choices=["instance", "nearest"], default="instance",
                   help="lifelong: errands by the instance's 2023 strategy or by ours "
                        "(nearest by true distance, batched)")
    b.add_argument("--service", default=None,
                   help="lifelong: drive the instance over HTTP through a fleet session on "
                        "this service (URL, or URL,URL,... for replicas on one Redis: the "
                        "steps go round them)")
    b.add_argument("--session", action="store_true", help="lifelong: drive the instance "
                   "through a library fleet session in this process (no server)")
    b.add_argument("--replicas", type=int, default=0,
                   help="lifelong: start Redis and this many replicas and drive the instance "
                        "through them, the steps going round (needs redis-server)")
    b.add_argument("--kill-every", type=int, default=0,
                   help="lifelong, with --replicas: SIGKILL a replica every this many steps "
                        "(it starts again at once)")
    b.add_argument("--window", type=int, default=1,
                   help="lifelong: joint actions the planner commits to per plan (robots "
                        "then never follow one another, so any may run late; default 1); "
                        "delays: the sessions' window (at least --step-every)")
    b.add_argument("--replan", action="store_true",
                   help="lifelong, in process: plan afresh every step, the window answered "
                        "but not followed (a fleet session's rule, to compare with --service)")
    b.add_argument("--rollouts", type=int, default=0,
                   help="lifelong: the planner compares exactly this many rollouts a step "
                        "(a session's 'rollouts': runs then do not depend on the machine's "
                        "speed; default 0, as many as half the step allows)")
    b.add_argument("--vda5050", action="store_true",
                   help="lifelong, through a session: it answers VDA 5050 order updates and "
                        "the robots report VDA 5050 state messages")
    b.add_argument("--referee", default=None,
                   help="lifelong: the start-kit referee binary (../shared/lorr/build-referee.sh)")
    b.add_argument("--instances", default=None,
                   help="lifelong, lorr2026: run every instance JSON in this folder (for "
                        "lorr2026: and below it) and write one table (OUT/table.md)")
    b.add_argument("--kit", default=None,
                   help="lorr2026: the 2026 start-kit built by ../shared/lorr/build-2026.sh")
    b.add_argument("--ticks", type=int, default=600,
                   help="lorr2026: simulated ticks per run (100 ms each); delays: ticks per "
                        "session (an action each)")
    b.add_argument("--step-every", type=int, default=1,
                   help="delays: ticks between steps (progress calls every tick)")
    b.add_argument("--delay-rate", type=float, default=0.05,
                   help="delays: the chance a tick that a robot not held is held")
    b.add_argument("--delay-max", type=int, default=10,
                   help="delays: a hold lasts 1 to this many ticks")
    b.add_argument("--progress-robots", type=int, default=0,
                   help="delays: also time progress calls of a following session this "
                        "large, in process and over HTTP (a server over Redis)")
    b.add_argument("--variant", type=int, default=None,
                   help="lorr2026: also run a variant of each instance with this seed "
                        "(other robots and tasks, heavier delays)")
    b.add_argument("--planner", choices=["operations", "cells"], default="operations",
                   help="lifelong: multi-action operations with LNS (default) or PIBT over "
                        "the cells with rollouts")
    b.add_argument("--guidance", choices=["auto", "none", "rows", "lanes"], default="auto",
                   help="lifelong, operations: the move costs of the distance tables (rows: "
                        "alternating one-way rows and columns, 3 against the flow, 5 past 60%% "
                        "robots per free cell; lanes: the rows and columns of one-wide "
                        "corridors alternate among themselves; default auto: lanes where 30%% "
                        "of the cells are such corridors, else none where the LNS over paths "
                        "runs, else rows)")
    b.add_argument("--depth", type=_depth, default="auto",
                   help="lifelong, operations: actions per operation, or auto: by robots per "
                        "free cell, 6 up to 42%%, 5 up to 60%%, 4 up to 80%%, else 3 "
                        "(default auto)")
    b.add_argument("--horizon", type=int, default=20,
                   help="lifelong, operations: where robots are at most 30%% of the free "
                        "cells, LNS over their paths across this many actions (default 20; "
                        "0: the operations' own LNS)")
    b.add_argument("--no-lns", action="store_true",
                   help="lifelong, operations: EPIBT's pass alone, no LNS after it")
    b.add_argument("--throttle", type=float, default=0.0,
                   help="lifelong, operations: the share of robots farthest from their goals "
                        "held back each step (default 0)")
    b.add_argument("--table-gib", type=_gib, default=1.0,
                   help="lifelong, in process: the bound of the planner's distance tables, "
                        "GiB (default 1; a table per robot must fit)")
    b.set_defaults(func=cmd_bench)

    lo = sub_parser("lorr", help="the League of Robot Runners 2026 start-kit")
    lo_sub = lo.add_subparsers(dest="lorr_command", required=True,
                               help="entry: write the kit's entry files")
    le = lo_sub.add_parser("entry", help="write the kit's three Python entry files "
                           "(planner, scheduler, executor) under DIR/python/, over this "
                           "installation's; run the kit from DIR")
    le.add_argument("dir", help="the folder the kit runs from")
    le.set_defaults(func=cmd_lorr_entry)

    w = sub_parser("warm", help="compile every kernel into numba's cache ahead of time")
    w.add_argument("groups", nargs="*",
                   help="kernel groups (default all: grid jump any_angle two_sided "
                        "jump_table fleet)")
    w.set_defaults(func=cmd_warm)

    s = sub_parser("serve", help="run the HTTP service (uvicorn); every setting is a "
                   "PLANNER_* variable (docs/DEPLOY.md)")
    s.add_argument("--host", default=None,
                   help="the address to listen on (default PLANNER_HOST, or 127.0.0.1)")
    s.add_argument("--port", type=int, default=None,
                   help="the port (default PLANNER_PORT, or 8000)")
    s.add_argument("--workers", type=int, default=None,
                   help="worker processes (default PLANNER_WORKERS, or 1)")
    s.set_defaults(func=cmd_serve)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)
