"""``cerlp-vln bench``: timing benchmarks (ratios against references measured in the same run)."""

from __future__ import annotations

import argparse

BENCHMARKS = ["visual_to_scan", "render", "tick", "safety", "sim", "clip"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="time the hot paths against their reference implementations",
                       description="Print per-stage timings and the speed-up over a reference implementation "
                                   "timed in the same run. Figures depend on the machine and its load.")
    p.add_argument("which", nargs="*", metavar="NAME",
                   help=f"benchmarks to run (default: all of {', '.join(BENCHMARKS)})")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.evaluation.bench import run_all
    from cerlp_vln.errors import InputError

    unknown = sorted(set(args.which) - set(BENCHMARKS))
    if unknown:
        raise InputError(f"unknown benchmark {unknown[0]!r} (known: {', '.join(BENCHMARKS)})")
    run_all(args.which or None, quick=args.quick)
    return 0
