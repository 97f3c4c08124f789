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

from cerlp_vln.config import apply_overrides, from_dict, load_yaml, non_negative, positive, resolve_config
from cerlp_vln.planning.base import LocalPlanner, PlannerInput
from cerlp_vln.planning.command import rotation_shim
from cerlp_vln.planning.dwa import critics
from cerlp_vln.planning.dwa.rollout import rollout
from cerlp_vln.planning.global_path import GlobalPathCfg, PathFollower


# Every control tick rolls out (v_samples x w_samples + v_samples + 3) targets for
# sim_time_s / sim_dt_s steps each. The bounds are far past any tuning (nav2 ships 20 x 20 samples
# over 1.7 s at 0.1 s); the cap on their product keeps one tick's trajectories near 50 MB.
MAX_ROLLOUT_STEPS = 2_000_000


@dataclass(frozen=True)
class DwaCfg:
    sim_time_s: float = field(default=2.0, metadata=positive(max=10.0))   # rollout horizon (README: 2.0 s)
    sim_dt_s: float = field(default=0.1, metadata={"min": 0.005, "max": 1.0})   # rollout step
    v_samples: int = field(default=6, metadata={"min": 2, "max": 200})    # README: vx_samples 6
    w_samples: int = field(default=20, metadata={"min": 3, "max": 400})   # README: vtheta_samples 20
    window_s: float = field(default=0.5, metadata=positive())     # targets reachable within this time
    v_min_mps: float = field(default=0.0, metadata=non_negative())   # slowest forward target (0: turn in place)
    footprint_padding_m: float = field(default=0.02, metadata={"min": 0.0})
    adaptive_padding: bool = True     # shrink the padding to the clearance the robot has now (gaps)
    escape_v_mps: float = field(default=-0.2, metadata={"max": 0.0})   # backing up when every rollout collides
    escape_time_s: float = field(default=1.0, metadata=non_negative())   # keep backing this long once started
    goal_tolerance_m: float = field(default=0.1, metadata=non_negative())   # stop when the goal is this close
    # > 0: turn on the spot first while the local goal is this far off the heading (nav2's
    # RotationShimController); 0 disables it.
    rotate_shim_rad: float = field(default=0.0, metadata={"min": 0.0, "max": 3.1416})
    critics: critics.CriticsCfg = critics.CriticsCfg()
    global_path: GlobalPathCfg = GlobalPathCfg()

    def __post_init__(self) -> None:
        targets = self.v_samples * self.w_samples + self.v_samples + 3
        steps = targets * max(round(self.sim_time_s / self.sim_dt_s), 1)
        if steps > MAX_ROLLOUT_STEPS:
            raise ValueError(f"v_samples x w_samples x sim_time_s / sim_dt_s gives {steps:.3g} rollout steps a tick "
                             f"(at most {MAX_ROLLOUT_STEPS:.0e})")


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
        self._follower = PathFollower(self.cfg.global_path)
        self._escape_left_s = 0.0
        self._escape_cmd = (0.0, 0.0)
        self.last_shares: dict[str, float] = {}

    # --- global path -------------------------------------------------------------------
    @property
    def follower(self) -> PathFollower:
        """The global path this episode (its costmap, A* path)."""
        return self._follower

    def local_goal(self, inp: PlannerInput, points_base: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """This period's scan into the costmap; (local goal, path window) in the base frame (the goal
        itself and None without a global path)."""
        if not self.cfg.global_path.enabled or inp.pose_world is None:
            return np.asarray(inp.goal_base, dtype=float), None
        return self._follower.local_goal(inp.pose_world, inp.goal_base, points_base, inp.body.width / 2.0, inp.dt_s,
                                         inp.hits_seen_from_m())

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
        if float(np.hypot(*inp.goal_base)) <= self.cfg.goal_tolerance_m:
            return self._brake(inp)
        pts = inp.scan.points_base()
        local_goal, path = self.local_goal(inp, pts)
        return self._limit(inp, *self.steer(inp, local_goal, path, pts))

    def steer(self, inp: PlannerInput, local_goal: np.ndarray, path: np.ndarray | None,
              pts: np.ndarray | None = None) -> tuple[float, float]:
        """The velocity the chosen rollout aims at (before one control period's acceleration limit)
        towards ``local_goal`` along ``path`` (base frame). A teacher labels with it (``train.dwa_teacher``)."""
        c, lim = self.cfg, inp.limits
        pts = inp.scan.points_base() if pts is None else pts     # the scan's points, once per tick
        # Only points the robot could reach within the horizon matter to the rollouts.
        reach = lim.v_max * c.sim_time_s + np.hypot(max(inp.body.l_front, inp.body.l_rear), inp.body.width / 2) + 0.5
        near = np.ascontiguousarray(pts[np.hypot(pts[:, 0], pts[:, 1]) < reach]) if len(pts) else np.zeros((0, 2))
        ctx = critics.CriticContext(local_goal, path, lim.v_max, lim.w_max)
        shim = rotation_shim(local_goal, c.rotate_shim_rad, lim.w_max) if self._escape_left_s <= 0.0 else None
        if shim is not None:
            # Goal behind: every end-point critic ties among turns on the spot, so turn explicitly.
            turn = np.array([shim])
            if self._clear(inp, near, turn)[0]:
                self.last_shares = {"rotate": 1.0}
                return 0.0, float(turn[0, 1])
        targets = self._targets(inp)
        r = self._roll(inp, near, targets)
        total, shares = critics.score(r, ctx, c.critics)
        best = int(np.argmin(total)) if np.isfinite(total).any() else -1
        # Stuck: nothing is admissible, or only standing still while already at rest (a local
        # minimum in a doorway); back out as the baseline's escape does, for escape_time_s.
        at_rest = abs(inp.v_mps) < 0.05 and abs(inp.w_radps) < 0.05
        idle = best >= 0 and abs(targets[best, 0]) < 1e-3 and abs(targets[best, 1]) < 1e-3
        if self._escape_left_s > 0.0:
            self._escape_left_s -= inp.dt_s
            v, w = self._escape_cmd if self._clear(inp, near, np.array([self._escape_cmd])) else (0.0, 0.0)
            self.last_shares = {"escape": 1.0}
        elif best < 0 or (idle and at_rest):
            v, w = self._escape(inp, near, ctx)
        else:
            self.last_shares = {k: float(val[best]) for k, val in shares.items()}
            v, w = targets[best]
        return float(v), float(w)

    @staticmethod
    def _limit(inp: PlannerInput, v: float, w: float) -> tuple[float, float]:
        """What one control period can reach (the sim enforces it too), within the limits."""
        lim = inp.limits
        v = float(np.clip(v, inp.v_mps - lim.a_v_max * inp.dt_s, inp.v_mps + lim.a_v_max * inp.dt_s))
        w = float(np.clip(w, inp.w_radps - lim.a_w_max * inp.dt_s, inp.w_radps + lim.a_w_max * inp.dt_s))
        return float(np.clip(v, -lim.v_max, lim.v_max)), float(np.clip(w, -lim.w_max, lim.w_max))

    def _brake(self, inp: PlannerInput) -> tuple[float, float]:
        return self._limit(inp, 0.0, 0.0)

    def _clear(self, inp: PlannerInput, pts: np.ndarray, targets: np.ndarray) -> np.ndarray:
        return self._roll(inp, pts, targets).collide_step < 0

    def _escape(self, inp: PlannerInput, pts: np.ndarray, ctx: critics.CriticContext) -> tuple[float, float]:
        """Back up (``escape_vel`` of the baseline) along the reverse arc the critics like best,
        or turn on the spot if only that is clear; stop if nothing is."""
        lim = inp.limits
        ws = np.linspace(-lim.w_max, lim.w_max, 9)
        cand = np.concatenate([np.stack([np.full(9, self.cfg.escape_v_mps), ws], 1),
                               np.stack([np.zeros(9), ws], 1)])
        r = self._roll(inp, pts, cand)
        total, _ = critics.score(r, ctx, self.cfg.critics)
        # Prefer backing up (it leaves the trap); turning on the spot only if no reverse arc is clear.
        total = total + np.where(cand[:, 0] < 0, 0.0, 100.0)
        self.last_shares = {"escape": 1.0}
        if not np.isfinite(total).any():
            return 0.0, 0.0
        k = int(np.argmin(total))
        self._escape_cmd = (float(cand[k, 0]), float(cand[k, 1]))
        self._escape_left_s = self.cfg.escape_time_s if cand[k, 0] < 0 else 0.0
        return self._escape_cmd


def make_dwa(config: str = "dwa", overrides: list[str] | None = None, **_: Any) -> DwaPlanner:
    """Registry factory: ``make_planner("dwa", config="dwa", overrides=["sim_time_s=1.5"])``."""
    return DwaPlanner(load_dwa_cfg(config, overrides))
