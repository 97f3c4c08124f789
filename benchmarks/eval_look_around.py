"""The look-around extension against the paper's rules, in a toy 2D room. TOY + PRIVILEGED.

NOT a CLIP result and NOT the project's simulator: a square room, one disc-shaped target, a
geometric oracle that scores each region by how much of it the target fills (what
``OracleScorer`` computes from a segmentation, here from geometry), plus Gaussian noise to
stand in for a real scorer's. The robot executes each high-level goal ideally: turn to it,
drive straight, stop 0.3 m short of a wall or 0.4 m short of the target (a perfect local
planner). It measures only the high-level policy: whether it finds the target and stops
near it within a decision budget.

    python benchmarks/eval_look_around.py [--episodes 300] [--noise 0.05]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.geometry import wrap_angle
from cerlp_vln.vln.rules import make_policy, region_headings_rad
from cerlp_vln.vln.stop import StopRule
from cerlp_vln.vln.config import load_vln_config

ROOM_M = 8.0          # square room side
TARGET_R_M = 0.25     # target disc radius
TARGET_H_M = 0.8      # target height (vertical image fraction)
WALL_MARGIN_M = 0.3   # the ideal local planner stops this far from a wall
TARGET_MARGIN_M = 0.4  # ... and this far from the target's edge
REACHED_M = 1.5       # a stop within this distance of the target centre is a success


def region_scores(pose, target, cam, fraction_scale, noise, rng) -> np.ndarray:
    """(3,) scores: s = 1 - exp(-f / f0), f = horizontal x vertical fraction of the region filled."""
    k = cam.intrinsics
    d = target - pose[:2]
    r = float(np.hypot(*d))
    bearing = float(wrap_angle(math.atan2(d[1], d[0]) - pose[2]))
    half = math.asin(min(1.0, TARGET_R_M / r))
    f = np.zeros(3)
    if abs(bearing) - half < math.pi / 2 - 1e-3:
        lo, hi = max(bearing - half, -1.5), min(bearing + half, 1.5)
        u_left, u_right = k.cx - k.fx * math.tan(hi), k.cx - k.fx * math.tan(lo)   # left positive yaw
        vfrac = min(1.0, k.fy * TARGET_H_M / r / k.height)
        edges = np.array([0, k.width / 3, 2 * k.width / 3, k.width]) - 0.5
        overlap = np.clip(np.minimum(edges[1:], u_right) - np.maximum(edges[:-1], u_left), 0, None)
        f = overlap / (k.width / 3) * vfrac
    s = 1.0 - np.exp(-f / fraction_scale) + rng.normal(0.0, noise, 3)
    return np.clip(s, 0.0, 1.0)


def execute(pose, goal, target) -> tuple[np.ndarray, float]:
    """Ideal local planner: face the goal, drive straight, stop short of walls and the target."""
    d = goal - pose[:2]
    dist = float(np.hypot(*d))
    if dist < 1e-9:
        return pose, 0.0
    u = d / dist
    lim = ROOM_M / 2 - WALL_MARGIN_M
    t_max = dist
    for axis in range(2):   # ray against the shrunken room walls
        if abs(u[axis]) > 1e-12:
            t_wall = ((lim if u[axis] > 0 else -lim) - pose[axis]) / u[axis]
            t_max = min(t_max, max(0.0, t_wall))
    m = target - pose[:2]   # ray against the inflated target disc
    rr = TARGET_R_M + TARGET_MARGIN_M
    tc = float(m @ u)
    disc = tc * tc - (float(m @ m) - rr * rr)
    if disc >= 0 and tc - math.sqrt(disc) >= 0:
        t_max = min(t_max, tc - math.sqrt(disc))
    xy = pose[:2] + t_max * u
    return np.array([xy[0], xy[1], math.atan2(u[1], u[0])]), t_max


def episode(policy_name, cfg, cam, rng, noise, max_decisions) -> dict:
    lim = ROOM_M / 2 - 0.6
    while True:
        pose = np.array([*rng.uniform(-lim, lim, 2), rng.uniform(-math.pi, math.pi)])
        target = rng.uniform(-lim, lim, 2)
        if np.hypot(*(target - pose[:2])) > 3.0:
            break
    policy = make_policy(policy_name, cfg.rules, cfg.look_around)
    stop = StopRule(cfg.stop)
    headings = region_headings_rad(cam)
    path = 0.0
    for n in range(1, max_decisions + 1):
        cmd = policy.decide(region_scores(pose, target, cam, cfg.oracle.fraction_scale, noise, rng), headings)
        if stop.update(cmd):
            ok = np.hypot(*(target - pose[:2])) < REACHED_M
            return {"result": "success" if ok else "false_stop", "decisions": n, "path_m": path}
        pose, moved = execute(pose, cmd.goal_world(pose), target)
        path += moved
    return {"result": "timeout", "decisions": max_decisions, "path_m": path}


VARIANTS = [("paper", "paper", []),
            ("look_around", "look_around", []),
            ("look_around, explore straight", "look_around", ["look_around.explore_best=false"])]


def main() -> None:
    global ROOM_M
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--noise", type=float, default=0.05, help="std of the Gaussian noise added to each score")
    ap.add_argument("--max-decisions", type=int, default=40)
    ap.add_argument("--room-m", type=float, default=ROOM_M)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    ROOM_M = args.room_m
    cam = load_embodiment("jackal").camera("front")
    print(f"TOY 2D room {ROOM_M:.0f} m, PRIVILEGED geometric oracle + noise {args.noise}, jackal 75 deg camera, "
          f"{args.episodes} episodes (same rooms for all), budget {args.max_decisions} decisions")
    print(f"{'policy':<32}{'success':>9}{'false stop':>12}{'timeout':>9}{'decisions*':>12}{'path m*':>9}")
    for label, name, overrides in VARIANTS:
        cfg = load_vln_config(overrides=overrides)
        # Episode i draws its room from seed (seed, i): every policy faces the same rooms.
        runs = [episode(name, cfg, cam, np.random.default_rng([args.seed, i]), args.noise, args.max_decisions)
                for i in range(args.episodes)]
        rate = {k: sum(r["result"] == k for r in runs) / len(runs) for k in ("success", "false_stop", "timeout")}
        wins = [r for r in runs if r["result"] == "success"] or [{"decisions": float("nan"), "path_m": float("nan")}]
        print(f"{label:<32}{rate['success']:>9.1%}{rate['false_stop']:>12.1%}{rate['timeout']:>9.1%}"
              f"{np.mean([r['decisions'] for r in wins]):>12.1f}{np.mean([r['path_m'] for r in wins]):>9.1f}")
    print("* mean over successful episodes")


if __name__ == "__main__":
    main()
