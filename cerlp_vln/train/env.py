"""What the trainer needs from a batched environment, and the DRL-DCLP reward (DCLP-FACTS sec. 5).

Observations are kept compact, ``Obs(ranges, body, state)``: pooled sector ranges instead of
the full ``(n_sectors, 6)`` points, because the sector directions are constants and the body
is repeated in every point; ``cerlp_vln.planning.features.point_features`` rebuilds the points
when a batch goes to the network. This is 101 floats a step instead of 548 (replay memory).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from cerlp_vln.train.curriculum import Stage

PROGRESS_WEIGHT = 2.0     # r = 2 (d_prev - d)
COLLISION_REWARD = -10.0  # replaces the progress term, terminates
GOAL_REWARD = 10.0        # replaces the progress term, terminates
GOAL_RADIUS_M = 0.2


class Obs(NamedTuple):
    """A batch of observations, one row per environment."""

    ranges: np.ndarray   # (n, n_sectors) pooled ranges (m), see planning.features.pool_sectors
    body: np.ndarray     # (n, 3) [L_front, L_rear, W/2] (m)
    state: np.ndarray    # (n, 8) [goal_dist, goal_angle, v, w, v_max, w_max, a_v_max, a_w_max]


class StepResult(NamedTuple):
    """One batched step. Finished environments are already reset: ``obs`` is their new first
    observation and ``final_obs`` the one that ended the episode (equal to ``obs`` elsewhere).
    ``terminated`` (goal or collision) stops bootstrapping; ``truncated`` (timeout) does not,
    as in DRL-DCLP (done = collision or goal only, DCLP-FACTS sec. 4)."""

    obs: Obs
    reward: np.ndarray       # (n,)
    terminated: np.ndarray   # (n,) bool
    truncated: np.ndarray    # (n,) bool
    final_obs: Obs
    reached: np.ndarray      # (n,) bool, goal reached this step


class VecEnv(Protocol):
    """A batch of ``n_envs`` navigation episodes advanced together (the 2D simulator implements it)."""

    n_envs: int

    def set_stage(self, stage: Stage) -> None:
        """Bodies, limits and worlds of episodes started from now on come from ``stage``."""

    def reset(self, seed: int) -> Obs:
        """Start every environment afresh (seeded)."""

    def step(self, actions: np.ndarray) -> StepResult:
        """Advance one control period with ``actions`` (n, 2) in [-1, 1]; the environment scales
        them with ``planning.command.scale_action`` and ``limit_command``, as the robot would."""


def dclp_reward(d_prev_m: np.ndarray, d_m: np.ndarray, collided: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DRL-DCLP reward: ``2 (d_prev - d)``; -10 on collision, +10 within 0.2 m of the goal, both terminal.

    Returns ``(reward, terminated, reached)``, each (n,). A collision wins over reaching the goal.
    """
    collided = np.asarray(collided, dtype=bool)
    reached = (np.asarray(d_m) < GOAL_RADIUS_M) & ~collided
    reward = PROGRESS_WEIGHT * (np.asarray(d_prev_m, dtype=np.float64) - d_m)
    reward = np.where(reached, GOAL_REWARD, reward)
    reward = np.where(collided, COLLISION_REWARD, reward)
    return reward.astype(np.float32), collided | reached, reached
