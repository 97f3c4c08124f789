"""DWA critics: one function each, ``(rollouts, ctx) -> cost[n_samples]`` (lower is better).

Each critic has ``weight`` and ``enabled`` under its own YAML block (nav2's critic convention);
``score`` sums the enabled ones and keeps each one's weighted share for logging.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from cerlp_vln.config import non_negative, positive
from cerlp_vln.geometry import wrap_angle


@dataclass(frozen=True)
class Rollouts:
    """Sampled trajectories in the base frame at the current tick."""

    targets: np.ndarray        # (S, 2) target v (m/s), w (rad/s)
    traj: np.ndarray           # (S, K, 3) x, y, yaw along each rollout
    collide_step: np.ndarray   # (S,) first step whose padded footprint holds a scan point, -1 if none
    min_clear_m: np.ndarray    # (S,) least point-to-footprint distance along the rollout


@dataclass(frozen=True)
class CriticContext:
    """What the critics know besides the rollouts (base frame)."""

    local_goal_base: np.ndarray          # (2,) the point to drive to now (path lookahead or goal)
    path_base: np.ndarray | None         # (k, 2) nearby part of the global path, or None
    v_max: float
    w_max: float


@dataclass(frozen=True)
class CriticCfg:
    weight: float = field(default=1.0, metadata=non_negative())   # a negative weight rewards what it penalises
    enabled: bool = True
    scale_m: float = field(default=0.3, metadata=positive())   # obstacle: length scale of the clearance cost (m)


def obstacle(r: Rollouts, ctx: CriticContext, cfg: CriticCfg) -> np.ndarray:
    """exp(-clearance / scale): near misses cost up to 1 (costmap inflation's decay, continuous)."""
    return np.exp(-np.maximum(r.min_clear_m, 0.0) / cfg.scale_m)


def goal_dist(r: Rollouts, ctx: CriticContext, cfg: CriticCfg) -> np.ndarray:
    """Distance from the rollout's end to the local goal (m) (``gdist_scale``)."""
    end = r.traj[:, -1, :2]
    return np.hypot(*(end - ctx.local_goal_base).T)


def path_dist(r: Rollouts, ctx: CriticContext, cfg: CriticCfg) -> np.ndarray:
    """Distance from the rollout's end to the nearest global-path point (m) (``pdist_scale``)."""
    if ctx.path_base is None or len(ctx.path_base) == 0:
        return np.zeros(len(r.targets))
    end = r.traj[:, -1, :2]
    d = end[:, None, :] - ctx.path_base[None, :, :]
    return np.sqrt(np.min(np.sum(d * d, axis=2), axis=1))


def heading(r: Rollouts, ctx: CriticContext, cfg: CriticCfg) -> np.ndarray:
    """|bearing of the local goal from the rollout's end pose| / pi, in [0, 1]."""
    end = r.traj[:, -1]
    bearing = np.arctan2(ctx.local_goal_base[1] - end[:, 1], ctx.local_goal_base[0] - end[:, 0])
    return np.abs(wrap_angle(bearing - end[:, 2])) / np.pi


def speed(r: Rollouts, ctx: CriticContext, cfg: CriticCfg) -> np.ndarray:
    """(v_max - v) / v_max: prefer going forward fast."""
    return (ctx.v_max - r.targets[:, 0]) / ctx.v_max


def twirl(r: Rollouts, ctx: CriticContext, cfg: CriticCfg) -> np.ndarray:
    """|w| / w_max: prefer straight motion among equals."""
    return np.abs(r.targets[:, 1]) / ctx.w_max


CRITICS: dict[str, Callable[[Rollouts, CriticContext, CriticCfg], np.ndarray]] = {
    "obstacle": obstacle, "goal_dist": goal_dist, "path_dist": path_dist,
    "heading": heading, "speed": speed, "twirl": twirl,
}


@dataclass(frozen=True)
class CriticsCfg:
    """Per-critic ``weight`` / ``enabled``; defaults start from the BARN baseline's ratios
    (occdist 0.1 : pdist 0.75 : gdist 1.0), then tuned on procedural worlds."""

    obstacle: CriticCfg = CriticCfg(weight=0.1)
    goal_dist: CriticCfg = CriticCfg(weight=1.0)
    path_dist: CriticCfg = CriticCfg(weight=0.75)
    heading: CriticCfg = CriticCfg(weight=0.0, enabled=False)
    speed: CriticCfg = CriticCfg(weight=0.0, enabled=False)
    twirl: CriticCfg = CriticCfg(weight=0.0, enabled=False)


def score(r: Rollouts, ctx: CriticContext, cfg: CriticsCfg) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Total cost (S,) with colliding rollouts at +inf, and each enabled critic's weighted share."""
    total = np.zeros(len(r.targets))
    shares: dict[str, np.ndarray] = {}
    for name, fn in CRITICS.items():
        c: CriticCfg = getattr(cfg, name)
        if not c.enabled or c.weight == 0.0:
            continue
        shares[name] = c.weight * fn(r, ctx, c)
        total += shares[name]
    total = np.where(r.collide_step >= 0, np.inf, total)
    return total, shares
