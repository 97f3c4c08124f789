"""Cross-embodiment table: one planner, many bodies, the same seeded procedural episodes.

For every shipped robot (DMR1-DMR7, Jackal) ``n_episodes`` episodes are drawn from seeded
procedural worlds (BARN-like cylinder fields and clutter, never BARN itself) with that robot's
body and limits, a start with room for the body and a goal it can reach (``SimVecEnv``'s
sampler, so each robot's episodes are the same for every planner). Each planner then drives
them with ``evaluation.barn.run_barn_episode``, the BARN evaluator's own loop: 0.1 s period,
lidar noise, collision wins, timeout. Robots without a lidar get a 360 deg one with the range
of their virtual scan (``scan:`` of the robot file), which is what DCLP sees on them.

    python benchmarks/eval_cross_embodiment.py --episodes 30 --workers 2
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np

from cerlp_vln.config import list_configs
from cerlp_vln.embodiment import Embodiment, Lidar, Mount, load_embodiment
from cerlp_vln.planning import make_planner
from cerlp_vln.train.curriculum import Stage

KINDS = {"barn_like": 0.5, "clutter": 0.5}
SUCCESS_M = 0.5


def robot_with_lidar(name: str, v_max: float | None = None) -> Embodiment:
    emb = load_embodiment(name, [f"limits.v_max={v_max}"] if v_max else None)
    if emb.lidar is None:
        sc = emb.scan
        emb = replace(emb, lidar=Lidar(beams=sc.bins, fov_deg=360.0, range_min=0.1, range_max=sc.range_max,
                                       mount=Mount()))
    return emb


def episodes_for(emb: Embodiment, n: int, seed: int, difficulty: float):
    """``n`` (world, start, goal) for this body, the same for every planner."""
    from cerlp_vln.train.sim_env import SimVecEnv

    b, m = emb.body, emb.limits
    hw = b.width / 2
    stage = Stage("eval", (b.l_front,) * 2, (b.l_rear,) * 2, (hw,) * 2, None, (m.v_max,) * 2, (m.w_max,) * 2,
                  (m.a_v_max,) * 2, (m.a_w_max,) * 2, world_difficulty=difficulty)
    body = np.tile([b.l_front, b.l_rear, hw], (n, 1))
    lim = np.tile([m.v_max, m.w_max, m.a_v_max, m.a_w_max], (n, 1))
    env = SimVecEnv(n, seed=seed, n_worlds=n, lidar=emb.lidar, range_noise_m=0.0, kinds=KINDS,
                    fixed_bodies=body, fixed_limits=lim)
    env.set_stage(stage)
    env.reset(seed)
    s = env.sim
    return [(s.worlds[s.env_world[e]], s.pose[e].copy(), s.goal[e].copy()) for e in range(n)]


def run_robot(robot: str, planner_name: str, n: int, seed: int, difficulty: float,
              planner_kwargs: dict | None = None) -> dict:
    import numba

    from cerlp_vln.evaluation.barn import run_barn_episode

    numba.set_num_threads(1)
    emb = robot_with_lidar(robot)
    planner = make_planner(planner_name, **(planner_kwargs or {}))
    rows = []
    for i, (world, start, goal) in enumerate(episodes_for(emb, n, seed, difficulty)):
        rng = np.random.default_rng([seed, i])
        status, t_s, _, _ = run_barn_episode(world, start, goal, emb, planner, rng, range_noise_m=0.01,
                                             success_m=SUCCESS_M)
        rows.append({"episode": i, "world": world.name, "status": status, "time_s": t_s,
                     "straight_m": round(math.hypot(*(goal - start[:2])), 3)})
    st = [r["status"] for r in rows]
    return {"robot": robot, "planner": planner_name, "n": n,
            "success": st.count("success") / n, "collision": st.count("collision") / n,
            "timeout": st.count("timeout") / n, "episodes": rows}


def _robot_task(task: tuple) -> dict:
    return run_robot(*task)


def run_table(robots: list[str] | None, planners: dict[str, dict], n: int, seed: int, difficulty: float,
              workers: int = 1, backend=None) -> list[dict]:
    """One (robot, planner) cell per task on ``backend`` (``backends.Backend``; default: ``workers``
    local processes); cells come back in (robot, planner) order whatever finished first."""
    from tqdm import tqdm

    from cerlp_vln.evaluation.backends import Backend, run_indexed

    robots = robots or list_configs("robots")
    tasks = [(r, p, n, seed, difficulty, planners[p]) for r in robots for p in planners]
    bar = tqdm(total=len(tasks), desc="cross-embodiment", unit="robot x planner", disable=not sys.stderr.isatty())
    out: list[dict | None] = [None] * len(tasks)
    try:
        for i, cell in run_indexed(_robot_task, enumerate(tasks), backend or Backend("local", workers)):
            out[i] = cell
            bar.update(1)
    finally:
        bar.close()
    return [c for c in out if c is not None]


def format_table(results: list[dict]) -> str:
    planners = list(dict.fromkeys(d["planner"] for d in results))
    robots = list(dict.fromkeys(d["robot"] for d in results))
    by = {(d["robot"], d["planner"]): d for d in results}
    head = f"{'robot':8}" + "".join(f" | {p + ' succ/coll/to':>22}" for p in planners)
    lines = [head, "-" * len(head)]
    for r in robots:
        cells = [by[(r, p)] for p in planners]
        lines.append(f"{r:8}" + "".join(f" | {c['success']:>6.0%} {c['collision']:>6.0%} {c['timeout']:>6.0%}  "
                                        for c in cells))
    return "\n".join(lines)
