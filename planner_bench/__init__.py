"""Benchmark runners behind ``planner bench paper|peers|service|load|fleet|maps|budgets|startup|cache|lifelong|lorr2026|delays``.

They need the ``bench`` extra (scipy for the oracle, tcod / pyastar2d / pathfinding as
peers, tqdm for progress bars): ``pip install -e '.[bench]'``.
"""
from __future__ import annotations

import sys
from pathlib import Path

DEFAULT_MOVINGAI = Path(__file__).resolve().parents[1].parent / "shared" / "movingai"


#: the suites that run on the MovingAI maps
NEEDS_MOVINGAI = ("peers", "fleet", "budgets")


def run_bench(args) -> int:
    movingai = Path(args.movingai) if args.movingai else DEFAULT_MOVINGAI
    out = Path(args.out)
    if args.suite == "paper":
        from .paper import run
        return run(out=out, movingai=movingai, queries=args.queries, quick=args.quick,
                   figures_dir=Path(args.figures) if args.figures else None)
    if args.suite == "lifelong":
        if not args.instance and not args.instances:
            print("planner bench lifelong needs an instance JSON or --instances DIR",
                  file=sys.stderr)
            return 2
        from .lifelong import run_folder, run_instance
        options = dict(assigner=args.assigner, window=args.window, service=args.service,
                       replicas=args.replicas, kill_every=args.kill_every,
                       replan=args.replan, vda=args.vda5050, rollouts=args.rollouts,
                       session=args.session, planner_kind=args.planner,
                       guidance=args.guidance, depth=args.depth, lns=not args.no_lns,
                       throttle=args.throttle, path_horizon=args.horizon,
                       table_bytes=int(args.table_gib * 2 ** 30))
        if args.instances:
            return run_folder(args.instances, args.steps, args.step_ms, args.referee, out,
                              **options)
        return run_instance(args.instance, args.steps, args.step_ms, args.referee, out,
                            **options)
    if args.suite == "lorr2026":
        if not (args.instance or args.instances) or not args.kit:
            print("planner bench lorr2026 needs an instance JSON (or --instances DIR) and "
                  "--kit KIT (../shared/lorr/build-2026.sh)", file=sys.stderr)
            return 2
        from .lorr2026 import run
        return run([x for x in (args.instance, args.instances) if x], args.kit,
                   args.ticks, out, args.variant)
    if args.suite == "delays":
        if not args.instance:
            print("planner bench delays needs an instance JSON", file=sys.stderr)
            return 2
        from .delays import run
        return run(args.instance, args.ticks, out, rate=args.delay_rate, most=args.delay_max,
                   rollouts=args.rollouts or 8, window=max(args.window, args.step_every),
                   step_every=args.step_every, progress_robots=args.progress_robots,
                   movingai=movingai,
                   errands="instance" if args.assigner == "instance" else "pool")
    if args.suite in NEEDS_MOVINGAI and not movingai.is_dir():
        print(f"planner bench {args.suite} needs the MovingAI maps: {movingai} is not a "
              "directory (give --movingai DIR)", file=sys.stderr)
        return 2
    if args.suite == "peers":
        from .peers import run
    elif args.suite == "fleet":
        from .fleet import run
    elif args.suite == "budgets":
        from .budgets import run
    elif args.suite == "startup":
        from .startup import run
    elif args.suite == "cache":
        from .cache import run
    elif args.suite == "maps":
        from .maps import run
    elif args.suite == "load":
        from .mixed_load import run
        result = run(out=out, movingai=movingai, queries=args.queries, quick=args.quick,
                     seconds=args.seconds)
        return 0 if result["valid_failures"] == 0 and result["hostile_5xx"] == 0 else 1
    else:
        from .service import run
    return run(out=out, movingai=movingai, queries=args.queries, quick=args.quick)
