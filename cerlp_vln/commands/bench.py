"""``cerlp-vln bench``: timing benchmarks (ratios against references measured in the same run)."""

from __future__ import annotations

import argparse
import json

from cerlp_vln.commands.options import number

BENCHMARKS = ["visual_to_scan", "render", "tick", "safety", "sim", "clip", "control"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="time the hot paths against their reference implementations",
                       description="Print per-stage timings and the speed-up over a reference implementation "
                                   "timed in the same run. Figures depend on the machine and its load.")
    p.add_argument("which", nargs="*", metavar="NAME",
                   help=f"benchmarks to run: {', '.join(BENCHMARKS)} (default: all but control)")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.add_argument("--scorer", default="oracle", choices=["auto", "clip", "oracle"],
                   help="control: the high level's scorer (default: %(default)s)")
    p.add_argument("--clip-weights", help="control: open_clip pretrained tag or local checkpoint (a file of random "
                                          "weights times the same as a trained one)")
    p.add_argument("--seconds", type=number(above=0.0, maximum=3600.0), default=20.0,
                   help="control: wall seconds per mode (default: %(default)s)")
    p.add_argument("--json", action="store_true", help="control: print one JSON object (period_p50_ms, "
                                                       "period_p99_ms, period_max_ms, decision_latency_p50_ms, ...)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.evaluation.bench import run_all
    from cerlp_vln.errors import InputError

    unknown = sorted(set(args.which) - set(BENCHMARKS))
    if unknown:
        raise InputError(f"unknown benchmark {unknown[0]!r} (known: {', '.join(BENCHMARKS)})")
    if args.json and args.which != ["control"]:
        raise InputError("--json applies to `bench control` alone")
    if "control" in args.which:
        from cerlp_vln.evaluation.control_bench import bench_control, format_control

        r = bench_control(args.scorer, args.clip_weights, 5.0 if args.quick else args.seconds)
        print(json.dumps(r) if args.json else format_control(r))
        rest = [w for w in args.which if w != "control"]
        if not rest:
            return 0
        args.which = rest
    run_all(args.which or None, quick=args.quick)
    return 0
