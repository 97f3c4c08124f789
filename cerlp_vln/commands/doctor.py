"""``cerlp-vln doctor``: one screen on what this machine has and what follows (``app/doctor.py``)."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("doctor", help="what this machine has (renderer, weights, rclpy, GPU) and what can run",
                       description="Checks the renderer and its render time, the CLIP and Depth Anything weights "
                                   "(and how to get them), rclpy, a GPU and the shipped DCLP weights' checksum. "
                                   "Exits 0 when the offline defaults (simulator, simulated depth, oracle scorer, "
                                   "DCLP) can run, 1 when they cannot.")
    p.add_argument("--json", action="store_true", help="print the checks as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import os

    # No model hub is reachable on many machines: look in the local caches only, never wait on the network.
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from cerlp_vln.app.doctor import run_checks

    checks = run_checks()
    can_run = all(c.ok for c in checks if c.required)
    if args.json:
        print(json.dumps({"offline_defaults_run": can_run, "checks": [c.__dict__ for c in checks]}))
        return 0 if can_run else 1
    print("\n".join(screen(checks)))
    return 0 if can_run else 1


def screen(checks) -> list[str]:
    """One line per check (ok / NO: required and missing / -: optional and missing), then the verdict."""
    width = max(len(c.name) for c in checks)
    lines = [f"{'ok ' if c.ok else ('NO ' if c.required else ' - ')} {c.name:<{width}}  {c.detail}" for c in checks]
    can_run = all(c.ok for c in checks if c.required)
    return lines + ["offline defaults (simulator, simulated depth, oracle scorer, DCLP): "
                    + ("can run: make run" if can_run else "CANNOT run: fix the NO lines above")]
