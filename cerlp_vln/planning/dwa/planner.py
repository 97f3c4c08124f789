"""DWA local planner: footprint-checked rollouts under acceleration limits, scored by critics.

Modes (``global_path.enabled``): follow an A* path re-planned on an occupancy grid of the scans
seen so far (the BARN Challenge's ``move_base`` + DWA baseline, which the paper's DWA row uses;
needs ``pose_world``), or plain goal-directed DWA (local goal = the goal itself).
Parameters: ``configs/planners/dwa.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cerlp_vln.config import apply_overrides, from_dict, load_yaml, positive, resolve_config
from cerlp_vln.geometry import se2_to_base, se2_to_world
from cerlp_vln.planning.base import LocalPlanner, PlannerInput
from cerlp_vln.planning.dwa import critics
from cerlp_vln.planning.dwa.rollout import rollout
from cerlp_vln.planning.global_path import GlobalPathCfg, OccupancyPlanner


@dataclass(frozen=True)
class DwaCfg:
    sim_time_s: float = field(default=2.0, metadata=positive())   # rollout horizon (README: 2.0 s)
    sim_dt_s: float = field(default=0.1, metadata=positive())     # rollout step
    v_samples: int = field(default=6, metadata={"min": 2})        # README: vx_samples 6
    w_samples: int = field(default=20, metadata={"min": 3})       # README: vtheta_samples 20
    window_s: float = field(default=0.5, metadata=positive())     # targets reachable within this time
    v_min_mps: float = 0.0                                        # slowest forward target (0: turn in place)
    footprint_padding_m: float = field(default=0.02, metadata={"min": 0.0})
    adaptive_padding: bool = True     # shrink the padding to the clearance the robot has now (gaps)
    escape_v_mps: float = -0.2                                    # backing up when every rollout collides
    critics: critics.CriticsCfg = critics.CriticsCfg()
    global_path: GlobalPathCfg = GlobalPathCfg()


def load_dwa_cfg(path: str = "dwa", overrides: list[str] | None = None) -> DwaCfg:
    """``configs/planners/dwa.yaml`` (or a path) -> ``DwaCfg``, with ``key=value`` overrides."""
    p = resolve_config("planners", path)
    data = load_yaml(p)
    if overrides:
        data = apply_overrides(data, overrides)
    return from_dict(DwaCfg, data, str(p))


class DwaPlanner(LocalPlanner):
    """Dynamic Window Approach with the rectangular footprint and optional global path."""

    name = "dwa"

    def __init__(self, cfg: DwaCfg):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._grid: OccupancyPlanner | None = None
        self._path: np.ndarray | None = None
        self._goal_world: np.ndarray | None = None
        self._since_plan_s = np.inf
        self.last_shares: dict[str, float] = {}

    # --- global path -------------------------------------------------------------------
    def _local_goal(self, inp: PlannerInput, points_base: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        gp = self.cfg.global_path
        if not gp.enabled or inp.pose_world is None:
            return np.asarray(inp.goal_base, dtype=float), None
        pose = np.asarray(inp.pose_world, dtype=float)
        goal_world = se2_to_world(pose, np.asarray(inp.goal_base, dtype=float))
        if self._grid is None or self._goal_world is None or np.hypot(*(goal_world - self._goal_world)) > 0.5:
            self._grid = OccupancyPlanner(gp, pose[:2], goal_world, inp.body.width / 2.0)
            self._goal_world, self._path, self._since_plan_s = goal_world, None, np.inf
        if len(points_base):
            self._grid.update(se2_to_world(pose, points_base))
        self._since_plan_s += inp.dt_s
        if self._path is None or self._since_plan_s >= gp.replan_period_s:
            self._path = self._grid.plan(pose[:2], goal_world)
            self._since_plan_s = 0.0
        if self._path is None:
            return np.asarray(inp.goal_base, dtype=float), None
        path = self._path
        k0 = int(np.argmin(np.hypot(*(path - pose[:2]).T)))
        seg = np.hypot(*np.diff(path[k0:], axis=0).T)
        along = np.concatenate([[0.0], np.cumsum(seg)])
        k_goal = k0 + int(np.searchsorted(along, gp.lookahead_m))
        k_win = k0 + int(np.searchsorted(along, gp.window_m))
        local = path[min(k_goal, len(path) - 1)]
        return se2_to_base(pose, local), se2_to_base(pose, path[k0:k_win + 1])

    # --- sampling and choice -------------------------------------------------------------
    def _targets(self, inp: PlannerInput) -> np.ndarray:
        c, lim = self.cfg, inp.limits
        v_lo = max(c.v_min_mps, inp.v_mps - lim.a_v_max * c.window_s)
        v_hi = min(lim.v_max, inp.v_mps + lim.a_v_max * c.window_s)
        w_lo = max(-lim.w_max, inp.w_radps - lim.a_w_max * c.window_s)
        w_hi = min(lim.w_max, inp.w_radps + lim.a_w_max * c.window_s)
        vs = np.linspace(v_lo, max(v_hi, v_lo), c.v_samples)
        ws = np.linspace(w_lo, max(w_hi, w_lo), c.w_samples)
        grid = np.stack(np.meshgrid(vs, ws, indexing="ij"), -1).reshape(-1, 2)
        # Always consider driving straight (an even w_samples misses w = 0), stopping and
        # turning on the spot.
        straight = np.stack([vs, np.zeros_like(vs)], 1) if w_lo <= 0.0 <= w_hi else np.zeros((0, 2))
        extra = np.array([[0.0, 0.0], [0.0, lim.w_max], [0.0, -lim.w_max]])
        return np.concatenate([grid, straight, extra])

    def _padding(self, inp: PlannerInput, pts: np.ndarray) -> float:
        """The configured padding, or less when the robot already stands closer than that to a
        point: otherwise every rollout "collides" at step 0 and the robot is stuck in a gap."""
        pad = self.cfg.footprint_padding_m
        if not self.cfg.adaptive_padding or len(pts) == 0:
            return pad
        b = inp.body
        ex = np.maximum(np.maximum(-b.l_rear - pts[:, 0], pts[:, 0] - b.l_front), 0.0)
        ey = np.maximum(np.abs(pts[:, 1]) - b.width / 2.0, 0.0)
        clear_now = float(np.min(np.hypot(ex, ey)))
        return min(pad, max(0.5 * clear_now, 0.0))

    def _roll(self, inp: PlannerInput, pts: np.ndarray, targets: np.ndarray) -> critics.Rollouts:
        c, b, lim = self.cfg, inp.body, inp.limits
        k = max(int(round(c.sim_time_s / c.sim_dt_s)), 1)
        traj = np.zeros((len(targets), k, 3))
        hit = np.zeros(len(targets), dtype=np.int64)
        clear = np.zeros(len(targets))
        rollout(pts, float(inp.v_mps), float(inp.w_radps), targets, lim.a_v_max, lim.a_w_max, c.sim_dt_s, k,
                b.l_front, b.l_rear, b.width / 2.0, self._padding(inp, pts), traj, hit, clear)
        return critics.Rollouts(targets, traj, hit, clear)

    def command(self, inp: PlannerInput) -> tuple[float, float]:
        c, lim = self.cfg, inp.limits
        pts = inp.scan.points_base()
        # Only points the robot could reach within the horizon matter to the rollouts.
        reach = lim.v_max * c.sim_time_s + np.hypot(max(inp.body.l_front, inp.body.l_rear), inp.body.width / 2) + 0.5
        near = np.ascontiguousarray(pts[np.hypot(pts[:, 0], pts[:, 1]) < reach]) if len(pts) else np.zeros((0, 2))
        local_goal, path = self._local_goal(inp, pts)
        ctx = critics.CriticContext(local_goal, path, lim.v_max, lim.w_max)
        targets = self._targets(inp)
        r = self._roll(inp, near, targets)
        total, shares = critics.score(r, ctx, c.critics)
        if np.isfinite(total).any():
            best = int(np.argmin(total))
            self.last_shares = {k: float(v[best]) for k, v in shares.items()}
            v, w = targets[best]
        else:
            v, w = self._escape(inp, near, local_goal)
        # The command is what one control period can reach (the sim enforces it too).
        v = float(np.clip(v, inp.v_mps - lim.a_v_max * inp.dt_s, inp.v_mps + lim.a_v_max * inp.dt_s))
        w = float(np.clip(w, inp.w_radps - lim.a_w_max * inp.dt_s, inp.w_radps + lim.a_w_max * inp.dt_s))
        return float(np.clip(v, -lim.v_max, lim.v_max)), float(np.clip(w, -lim.w_max, lim.w_max))

    def _escape(self, inp: PlannerInput, pts: np.ndarray, local_goal: np.ndarray) -> tuple[float, float]:
        """Every forward rollout collides: back up (turning towards the goal side) if the rear
        is clear over a short horizon, else stop (``escape_vel`` of the baseline)."""
        turn = float(np.sign(np.arctan2(local_goal[1], local_goal[0])) or 1.0)
        cand = np.array([[self.cfg.escape_v_mps, -turn * 0.5 * inp.limits.w_max], [self.cfg.escape_v_mps, 0.0],
                         [0.0, turn * inp.limits.w_max]])
        r = self._roll(inp, pts, cand)
        ok = np.flatnonzero(r.collide_step < 0)
        self.last_shares = {"escape": 1.0}
        if len(ok):
            return tuple(cand[ok[0]])
        # Even then, prefer the candidate that collides latest (its padding may be the culprit).
        k = int(np.argmax(np.where(r.collide_step < 0, 10**6, r.collide_step)))
        return tuple(cand[k]) if r.collide_step[k] > 2 else (0.0, 0.0)


def make_dwa(config: str = "dwa", overrides: list[str] | None = None, **_: Any) -> DwaPlanner:
    """Registry factory: ``make_planner("dwa", config="dwa", overrides=["sim_time_s=1.5"])``."""
    return DwaPlanner(load_dwa_cfg(config, overrides))
