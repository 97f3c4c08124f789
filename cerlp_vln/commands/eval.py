"""``cerlp-vln eval barn | vln``: the benchmarks (``cerlp_vln/evaluation/``), printed and saved."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cerlp_vln.commands.safety_args import add_safety_args, safety_config
from cerlp_vln.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="evaluate planners on benchmarks (barn, vln)")
    sub = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    b = sub.add_parser("barn", help="BARN worlds in the 2D simulator: SR / CR / TO and both metrics")
    b.add_argument("--barn-dir", required=True, help="folder laid out like the BARN dataset (cylinder_files/, path_files/)")
    b.add_argument("--worlds", default=None, help="1,7,13 or 1-50 (inclusive; default: every world in the folder)")
    b.add_argument("--runs", type=int, default=1, help="runs per world (differ by lidar noise) (default: %(default)s)")
    b.add_argument("--planner", default="dwa", help="local planner: dwa | dclp (default: %(default)s)")
    b.add_argument("--planner-set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a planner config key (repeatable)")
    b.add_argument("--robot", default="jackal", help="robot config name or ROBOT.yaml (default: %(default)s)")
    b.add_argument("--v-max", type=float, default=0.5, help="v_max of the run (m/s); metric_paper uses it (default: %(default)s)")
    add_safety_args(b, "off")
    b.add_argument("--sensor", default="lidar", choices=["lidar", "camera+lidar", "camera"],
                   help="what the planner sees: the lidar; the robot's cameras (rendered by MuJoCo, depth model, "
                        "scale correction, visual-to-scan) with the lidar outside their view; cameras only (default: %(default)s)")
    b.add_argument("--depth", default="simulated",
                   help="camera sensors: simulated | ground-truth | a depth model (default: %(default)s)")
    b.add_argument("--range-noise", type=float, default=0.01, help="lidar range noise std (m) (default: %(default)s)")
    b.add_argument("--workers", type=int, default=1, help="parallel processes (default: %(default)s)")
    b.add_argument("--seed", type=int, default=0, help="seed of the lidar noise (default: %(default)s)")
    b.add_argument("--json", default=None, metavar="OUT.json", help="per-trial rows and the summary")
    b.add_argument("--plot", default=None, metavar="DIR", help="one PNG per trial")
    b.set_defaults(func=_barn)
    v = sub.add_parser("vln", help="goal-reach of the VLN application over seeded rooms (or logged episodes)")
    v.add_argument("--episodes", type=int, default=12, help="episodes per robot (default: %(default)s)")
    v.add_argument("--seed", type=int, default=0, help="room seed of the first episode (default: %(default)s)")
    v.add_argument("--robot", action="append", default=None, metavar="ROBOT", help="robot config (repeatable; default dmr1)")
    v.add_argument("--scorer", default="oracle", choices=["auto", "clip", "oracle"], help="(default: %(default)s)")
    v.add_argument("--clip-weights", help="open_clip pretrained tag or local checkpoint")
    v.add_argument("--planner", default="dclp", help="local planner (default: %(default)s)")
    add_safety_args(v, "on")
    v.add_argument("--depth", default="simulated", help="simulated | ground-truth | a depth model (default: %(default)s)")
    v.add_argument("--vln-config", default="default",
                   help="configs/vln/NAME.yaml or a path: default (the paper's rules), look_around (ours) (default: %(default)s)")
    v.add_argument("--policy", default=None, choices=["paper", "look_around"],
                   help="override the config's high-level policy")
    v.add_argument("--max-time", type=float, default=90.0, help="simulated seconds per episode")
    v.add_argument("--workers", type=int, default=1, help="parallel processes")
    v.add_argument("--log-dir", default=None, help="also record every episode (.rrd) here")
    v.add_argument("--logs", default=None, metavar="DIR", help="evaluate logged episodes in DIR instead of running")
    v.add_argument("--json", default=None, metavar="OUT.json", help="per-episode rows and the summary")
    v.add_argument("--plot", default=None, metavar="OUT.png", help="outcomes per robot as a bar chart")
    v.set_defaults(func=_vln)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def _barn(args: argparse.Namespace) -> int:
    from cerlp_vln.evaluation import barn as ev
    from cerlp_vln.fileio import atomic_write_json

    if args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    specs = ev.prepare(args.barn_dir, args.worlds, args.runs, args.planner, args.robot, args.v_max, args.seed,
                       args.range_noise, args.plot, tuple(args.planner_set), args.sensor, args.depth,
                       safety_config(args))
    t0 = time.perf_counter()
    rows = ev.run_trials(specs, workers=args.workers)
    wall_s = time.perf_counter() - t0
    summary = ev.summarize(rows)
    title = (f"eval barn: {args.planner} on {summary['n_worlds']} worlds x {args.runs} runs, robot {args.robot}, "
             f"v_max {args.v_max} m/s, {args.sensor}, safety {args.safety}, seed {args.seed} ({wall_s:.0f} s wall, {args.workers} workers)")
    print(ev.format_table(summary, title))
    if args.json:
        out = {"sr": summary["sr"], "cr": summary["cr"], "to": summary["to"],
               "metric_paper": summary["metric_paper"], "metric_barn": summary["metric_barn"],
               "summary": summary, "wall_s": wall_s, "config": ev.config_of(specs), "trials": rows}
        atomic_write_json(Path(args.json), out)
        print(f"wrote {args.json}")
    return 0


def _vln(args: argparse.Namespace) -> int:
    import sys

    from cerlp_vln.evaluation import vln as ev
    from cerlp_vln.fileio import atomic_write_json

    if args.workers < 1 or args.episodes < 1:
        raise InputError("--workers and --episodes must be >= 1")
    t0 = time.perf_counter()
    if args.logs:
        rows = ev.rows_from_logs(args.logs)
        what = f"{len(rows)} logged episodes in {args.logs}"
    else:
        from cerlp_vln.embodiment import load_embodiment

        robots = args.robot or ["dmr1"]
        for r in robots:
            load_embodiment(r)  # bad names fail here, before any episode runs
        specs = ev.episode_specs(args.episodes, args.seed, robots, planner=args.planner, scorer=args.scorer,
                                 depth=args.depth, policy=args.policy, vln_config=args.vln_config,
                                 max_time_s=args.max_time,
                                 log_dir=args.log_dir, clip_weights=args.clip_weights, safety=safety_config(args))
        rows_path = Path(args.json).with_suffix(".rows.jsonl") if args.json else None
        if rows_path and rows_path.exists():
            rows_path.unlink()
        rows = ev.run_all(specs, args.workers, rows_path, progress=sys.stderr.isatty())
        what = (f"{args.episodes} rooms x {len(robots)} robots, seed {args.seed}, planner {args.planner}, "
                f"vln config {args.vln_config}" + (f", policy {args.policy}" if args.policy else "")
                + f", depth {args.depth}, safety {args.safety}")
    wall_s = time.perf_counter() - t0
    summary = ev.summarize(rows)
    title = f"eval vln: {what} ({wall_s:.0f} s wall, {args.workers} workers)"
    print(ev.format_table(summary, title))
    if args.plot:
        print(f"picture: {ev.plot_summary(summary, args.plot, title)}")
    if args.json:
        out = {k: summary.get(k) for k in ("goal_reach", "spl", "cr", "to", "wrong_object")}
        atomic_write_json(Path(args.json), {**out, "summary": summary, "wall_s": wall_s, "episodes": rows})
        print(f"wrote {args.json}")
    return 0
