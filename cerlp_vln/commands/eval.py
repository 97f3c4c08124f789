"""``cerlp-vln eval barn``: run a local planner on BARN worlds and print / save the scores.

``eval`` holds one sub-subcommand per benchmark (``barn`` now; ``vln`` later).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cerlp_vln.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="evaluate planners on benchmarks (barn)")
    sub = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    b = sub.add_parser("barn", help="BARN worlds in the 2D simulator: SR / CR / TO and both metrics")
    b.add_argument("--barn-dir", required=True, help="folder laid out like the BARN dataset (cylinder_files/, path_files/)")
    b.add_argument("--worlds", default=None, help="0,6,12 or 0-49 (inclusive; default: every world in the folder)")
    b.add_argument("--runs", type=int, default=1, help="runs per world (differ by lidar noise)")
    b.add_argument("--planner", default="dwa", help="registered local planner (dwa, ...)")
    b.add_argument("--planner-set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a planner config key (repeatable)")
    b.add_argument("--robot", default="jackal", help="robot config name or ROBOT.yaml (default jackal)")
    b.add_argument("--v-max", type=float, default=0.5, help="v_max of the run (m/s); metric_paper uses it")
    b.add_argument("--sensor", default="lidar", choices=["lidar"], help="what the planner sees")
    b.add_argument("--range-noise", type=float, default=0.01, help="lidar range noise std (m)")
    b.add_argument("--workers", type=int, default=1, help="parallel processes")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--json", default=None, metavar="OUT.json", help="per-trial rows and the summary")
    b.add_argument("--plot", default=None, metavar="DIR", help="one PNG per trial")
    b.set_defaults(func=_barn)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def _barn(args: argparse.Namespace) -> int:
    from cerlp_vln.app import evaluate_barn as ev
    from cerlp_vln.fileio import atomic_write_json

    if args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    specs = ev.prepare(args.barn_dir, args.worlds, args.runs, args.planner, args.robot, args.v_max, args.seed,
                       args.range_noise, args.plot, tuple(args.planner_set))
    t0 = time.perf_counter()
    rows = ev.run_trials(specs, workers=args.workers)
    wall_s = time.perf_counter() - t0
    summary = ev.summarize(rows)
    title = (f"eval barn: {args.planner} on {summary['n_worlds']} worlds x {args.runs} runs, robot {args.robot}, "
             f"v_max {args.v_max} m/s, {args.sensor}, seed {args.seed} ({wall_s:.0f} s wall, {args.workers} workers)")
    print(ev.format_table(summary, title))
    if args.json:
        out = {"sr": summary["sr"], "cr": summary["cr"], "to": summary["to"],
               "metric_paper": summary["metric_paper"], "metric_barn": summary["metric_barn"],
               "summary": summary, "wall_s": wall_s, "config": ev.config_of(specs), "trials": rows}
        atomic_write_json(Path(args.json), out)
        print(f"wrote {args.json}")
    return 0
