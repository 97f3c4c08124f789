"""``--safety on|off`` and ``--safety-config``: the same two options for every command that drives a robot."""

from __future__ import annotations

import argparse


def add_safety_args(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--safety", choices=["on", "off"], default=default,
                   help="the safety layer behind the local planner: velocity smoother, footprint collision monitor, "
                        "recovery (default: %(default)s)")
    p.add_argument("--safety-config", default="default", metavar="NAME",
                   help="configs/safety/NAME.yaml or a path (default: %(default)s)")


def safety_config(args: argparse.Namespace) -> str | None:
    """The safety config to build the layer from, or None when ``--safety off``."""
    return args.safety_config if args.safety == "on" else None
