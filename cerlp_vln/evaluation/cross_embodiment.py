"""Cross-embodiment table: one planner, many bodies, the same seeded episodes.

For every shipped robot (DMR1-DMR7, Jackal) ``n_episodes`` episodes are drawn from seeded
procedural worlds (BARN-like cylinder fields and clutter, never BARN itself) or furnished rooms
(``worlds="rooms"``: eval vln's rooms, point to point) with that robot's
body and limits, a start with room for the body and a goal it can reach (``SimVecEnv``'s
sampler, so each robot's episodes are the same for every planner). Each planner then drives
them with ``evaluation.barn.run_barn_episode``, the BARN evaluator's own loop: 0.1 s period,
lidar noise, collision wins, timeout. Robots without a lidar get a 360 deg one with the range
of their virtual scan (``scan:`` of the robot file), which is what DCLP sees on them.

    cerlp-vln eval bodies --episodes 30 --workers 2 [--worlds rooms] [--json OUT.json]
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np

from cerlp_vln.config import list_configs
from cerlp_vln.embodiment import Embodiment, Lidar, Mount, load_embodiment
from cerlp_vln.evaluation.bodies_table import SUCCESS_M, WORLDS
from cerlp_vln.planning import make_planner
from cerlp_vln.sim.pedestrians import PERSON_RADIUS_M, Crowd, random_walkers
from cerlp_vln.train.curriculum import Stage


def robot_with_lidar(name: str, v_max: float | None = None) -> Embodiment:
    emb = load_embodiment(name, [f"limits.v_max={v_max}"] if v_max else None)
    if emb.lidar is None:
        sc = emb.scan
        emb = replace(emb, lidar=Lidar(beams=sc.bins, fov_deg=360.0, range_min=0.1, range_max=sc.range_max,
                                       mount=Mount()))
    return emb


def episodes_for(emb: Embodiment, n: int, seed: int, difficulty: float, worlds: str = "procedural"):
    """``n`` (world, start, goal) for this body in ``WORLDS[worlds]``, the same for every planner."""
    from cerlp_vln.train.sim_env import SimVecEnv

    b, m = emb.body, emb.limits
    hw = b.width / 2
    stage = Stage("eval", (b.l_front,) * 2, (b.l_rear,) * 2, (hw,) * 2, None, (m.v_max,) * 2, (m.w_max,) * 2,
                  (m.a_v_max,) * 2, (m.a_w_max,) * 2, world_difficulty=difficulty)
    body = np.tile([b.l_front, b.l_rear, hw], (n, 1))
    lim = np.tile([m.v_max, m.w_max, m.a_v_max, m.a_w_max], (n, 1))
    env = SimVecEnv(n, seed=seed, n_worlds=n, lidar=emb.lidar, range_noise_m=0.0, kinds=WORLDS[worlds],
                    fixed_bodies=body, fixed_limits=lim)
    env.set_stage(stage)
    env.reset(seed)
    s = env.sim
    return [(s.worlds[s.env_world[e]], s.pose[e].copy(), s.goal[e].copy()) for e in range(n)]


def crowd_for(world, start: np.ndarray, goal: np.ndarray, n_people: int, behaviour: str, seed) -> Crowd | None:
    """``n_people`` random walkers in an episode's world (none starting within 1 m of the
    robot's start or 0.6 m of its goal), seeded by the episode: the same for every planner."""
    if n_people <= 0:
        return None
    return random_walkers(world, n_people, np.random.default_rng(seed), legs=3,
                          keep_clear=[(start[0], start[1], 1.0 + PERSON_RADIUS_M), (goal[0], goal[1], 0.6)]
                          ).with_behaviour(behaviour)


def run_robot(robot: str, planner_name: str, n: int, seed: int, difficulty: float,
              planner_kwargs: dict | None = None, worlds: str = "procedural", pedestrians: int = 0,
              pedestrian_behaviour: str = "yielding") -> dict:
    import numba

    from cerlp_vln.evaluation.barn import run_barn_episode

    numba.set_num_threads(1)
    emb = robot_with_lidar(robot)
    planner = make_planner(planner_name, **(planner_kwargs or {}))
    rows = []
    for i, (world, start, goal) in enumerate(episodes_for(emb, n, seed, difficulty, worlds)):
        rng = np.random.default_rng([seed, i])
        crowd = crowd_for(world, start, goal, pedestrians, pedestrian_behaviour, [seed, i, 17])
        ep = run_barn_episode(world, start, goal, emb, planner, rng, range_noise_m=0.01, success_m=SUCCESS_M,
                              crowd=crowd)
        rows.append({"episode": i, "world": world.name, "status": ep.status, "time_s": ep.time_s,
                     "straight_m": round(math.hypot(*(goal - start[:2])), 3), "hit": ep.hit,
                     "pedestrians": 0 if crowd is None else len(crowd)})
    st = [r["status"] for r in rows]
    return {"robot": robot, "planner": planner_name, "n": n, "worlds": worlds, "pedestrians": pedestrians,
            "pedestrian_behaviour": pedestrian_behaviour if pedestrians else None,
            "success": st.count("success") / n, "collision": st.count("collision") / n,
            "collision_person": sum(r["hit"] == "person" for r in rows) / n,
            "timeout": st.count("timeout") / n, "episodes": rows}


def _robot_task(task: tuple) -> dict:
    return run_robot(*task)


def run_table(robots: list[str] | None, planners: dict[str, dict], n: int, seed: int, difficulty: float,
              workers: int = 1, backend=None, worlds: str = "procedural", pedestrians: int = 0,
              pedestrian_behaviour: str = "yielding") -> list[dict]:
    """One (robot, planner) cell per task on ``backend`` (``backends.Backend``; default: ``workers``
    local processes); cells come back in (robot, planner) order whatever finished first."""
    from tqdm import tqdm

    from cerlp_vln.evaluation.backends import Backend, run_indexed

    robots = robots or list_configs("robots")
    tasks = [(r, p, n, seed, difficulty, planners[p], worlds, pedestrians, pedestrian_behaviour)
             for r in robots for p in planners]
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
    if any(d.get("pedestrians") for d in results):
        lines.append("collisions with people: " + ", ".join(
            f"{d['robot']} {d['planner']} {d['collision_person']:.0%}" for d in results))
    return "\n".join(lines)
