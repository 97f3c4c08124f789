"""``cerlp-vln eval bodies``: every shipped robot, point to point, each local planner on the same episodes.

The cross-embodiment table of the paper's claim (one policy for any rectangular robot): per robot
(its body and limits, a 360-degree lidar where it has none) and planner, the success, collision and
timeout rates over ``--episodes`` seeded episodes in procedural worlds (BARN-like fields and clutter)
or in eval vln's furnished rooms (``--worlds rooms``, never a training world).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from cerlp_vln.commands.options import add_pedestrian_behaviour, integer, number, people_count, seed, trial_count
from cerlp_vln.errors import ConfigError, InputError
from cerlp_vln.evaluation.bodies_table import SUCCESS_M, WORLDS

WORLD_CHOICES = tuple(WORLDS)


def register_bodies(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("bodies", help="every shipped robot, point to point: each planner's success / collision / "
                                      "timeout on the same seeded episodes",
                       description=__doc__.splitlines()[0] + f" Success: within {SUCCESS_M} m of the goal; "
                                   "timeout 100 s.")
    b.add_argument("--episodes", type=trial_count, default=30, help="episodes per robot (default: %(default)s)")
    b.add_argument("--seed", type=seed, default=12345, help="episode seed, >= 0 (default: %(default)s)")
    b.add_argument("--worlds", choices=WORLD_CHOICES, default="procedural",
                   help="procedural: BARN-like fields and clutter; rooms: eval vln's furnished rooms "
                        "(default: %(default)s)")
    b.add_argument("--difficulty", type=number(minimum=0.0, maximum=1.0), default=0.5,
                   help="procedural worlds' density, 0..1 (default: %(default)s)")
    b.add_argument("--pedestrians", type=people_count, default=0, metavar="N",
                   help="N people walking through every episode's world (default: %(default)s)")
    add_pedestrian_behaviour(b, "yielding")
    b.add_argument("--robots", default=None, metavar="R1,R2",
                   help="shipped robot names or robot YAMLs, comma-separated (default: every shipped robot)")
    b.add_argument("--planners", default="dclp,dwa", metavar="P1,P2", help="(default: %(default)s)")
    b.add_argument("--weights", default=None, metavar="NAME|POLICY.pt",
                   help="DCLP weights: a shipped name (v1, v2) or your policy.pt (default: the default weights)")
    b.add_argument("--workers", type=integer(minimum=1, maximum=256), default=1,
                   help="parallel processes (default: %(default)s)")
    b.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="ray: one Ray task per (robot, planner) (default: %(default)s)")
    b.add_argument("--ray-address", default=None, metavar="ADDR", help="a running Ray cluster (default: a local one)")
    b.add_argument("--json", default=None, metavar="OUT.json",
                   help="the config and one row per robot and planner (success, collision, timeout, episodes)")
    b.set_defaults(func=_bodies)


def _checked(args: argparse.Namespace) -> tuple[list[str], dict[str, dict]]:
    """The robots and the planners' arguments, every name checked before an episode runs."""
    from cerlp_vln.config import list_configs, resolve_config
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.fileio import check_output_file
    from cerlp_vln.planning import list_planners
    from cerlp_vln.planning.dclp.registry import weights_path

    robots = [r.strip() for r in args.robots.split(",")] if args.robots else list_configs("robots")
    for r in robots:
        if not r:
            raise InputError(f"--robots {args.robots!r}: an empty name")
        try:
            resolve_config("robots", r)
        except ConfigError as exc:
            raise InputError(f"--robots {r}: {exc.message}") from None
        load_embodiment(r)                       # a robot YAML of the user's: its errors name it
    planners = [p.strip() for p in args.planners.split(",")]
    unknown = [p for p in planners if p not in list_planners()]
    if unknown or len(set(planners)) != len(planners):
        raise InputError(f"--planners {args.planners!r}: " + (f"unknown {unknown} (known: {', '.join(list_planners())})"
                                                              if unknown else "a planner named twice"))
    if args.weights is not None:
        weights_path(args.weights, "--weights")
    if args.json:
        check_output_file(args.json, "--json")
    kwargs = {p: ({"weights": args.weights} if p.startswith("dclp") and args.weights else {}) for p in planners}
    return robots, kwargs


def _bodies(args: argparse.Namespace) -> int:
    robots, planners = _checked(args)
    from cerlp_vln.evaluation.backends import Backend
    from cerlp_vln.evaluation.cross_embodiment import format_table, run_table
    from cerlp_vln.fileio import atomic_write_json

    t0 = time.perf_counter()
    results = run_table(robots, planners, args.episodes, args.seed, args.difficulty,
                        backend=Backend(args.backend, args.workers, args.ray_address), worlds=args.worlds,
                        pedestrians=args.pedestrians, pedestrian_behaviour=args.pedestrian_behaviour)
    wall = time.perf_counter() - t0
    where = "procedural worlds (BARN-like and clutter" if args.worlds == "procedural" else "furnished rooms (eval vln's"
    print(f"eval bodies: {args.episodes} seeded episodes per robot in {where}, difficulty {args.difficulty}, "
          f"seed {args.seed}), success within {SUCCESS_M} m, timeout 100 s"
          + (f", {args.pedestrians} {args.pedestrian_behaviour} people" if args.pedestrians else "")
          + f" ({wall:.0f} s wall)")
    print(format_table(results))
    if args.json:
        config = {k: getattr(args, k) for k in ("episodes", "seed", "worlds", "difficulty", "pedestrians",
                                                 "pedestrian_behaviour", "robots", "planners", "weights")}
        atomic_write_json(Path(args.json), {"config": config, "wall_s": wall, "results": results})
        print(f"wrote {args.json}", file=sys.stderr)
    return 0
