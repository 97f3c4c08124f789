"""A tiny, honest synthetic environment for training tests: a point robot in free space.

``FreeSpacePointEnv`` is a unicycle (x, y, yaw) with a goal 1-3 m away and no obstacles: every
sector reads range_max and nothing can be hit. It implements ``cerlp_vln.train.env.VecEnv``
with the real reward, action scaling and acceleration clipping, so the trainer runs end to end
without the 2D simulator. It is not a navigation benchmark.
"""

from __future__ import annotations

import numpy as np
import pytest

from cerlp_vln.planning.command import limit_command, scale_action
from cerlp_vln.planning.features import state_features
from cerlp_vln.train.curriculum import CurriculumConfig, Stage, sample_bodies, sample_limits
from cerlp_vln.train.env import Obs, StepResult, dclp_reward


class FreeSpacePointEnv:
    def __init__(self, n_envs: int = 4, n_sectors: int = 90, range_max_m: float = 10.0, dt_s: float = 0.2,
                 max_steps: int = 60):
        self.n_envs, self.n_sectors, self.range_max_m = n_envs, n_sectors, range_max_m
        self.dt_s, self.max_steps = dt_s, max_steps
        self.stage: Stage | None = None
        self.rng = np.random.default_rng(0)

    def set_stage(self, stage: Stage) -> None:
        self.stage = stage

    def _start(self, idx: np.ndarray) -> None:
        k = len(idx)
        self.pose[idx] = 0.0
        self.vel[idx] = 0.0
        self.t[idx] = 0
        r, a = self.rng.uniform(1.0, 3.0, k), self.rng.uniform(-np.pi, np.pi, k)
        self.goal[idx] = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        self.body[idx] = sample_bodies(self.stage, k, self.rng)
        self.limits[idx] = sample_limits(self.stage, k, self.rng)

    def _goal_base(self) -> np.ndarray:
        d = self.goal - self.pose[:, :2]
        c, s = np.cos(self.pose[:, 2]), np.sin(self.pose[:, 2])
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)

    def _obs(self) -> Obs:
        ranges = np.full((self.n_envs, self.n_sectors), self.range_max_m, np.float32)
        return Obs(ranges, self.body.copy(), state_features(self._goal_base(), self.vel, self.limits))

    def reset(self, seed: int) -> Obs:
        n = self.n_envs
        self.rng = np.random.default_rng(seed)
        self.pose, self.vel, self.goal = np.zeros((n, 3)), np.zeros((n, 2)), np.zeros((n, 2))
        self.body, self.limits = np.zeros((n, 3), np.float32), np.zeros((n, 4), np.float32)
        self.t = np.zeros(n, np.int64)
        self._start(np.arange(n))
        return self._obs()

    def step(self, actions: np.ndarray) -> StepResult:
        d_prev = np.hypot(*(self.goal - self.pose[:, :2]).T)
        cmd = limit_command(scale_action(actions, self.limits), self.vel, self.limits, self.dt_s)
        self.vel = cmd
        yaw = self.pose[:, 2] + cmd[:, 1] * self.dt_s
        self.pose[:, 0] += cmd[:, 0] * np.cos(yaw) * self.dt_s
        self.pose[:, 1] += cmd[:, 0] * np.sin(yaw) * self.dt_s
        self.pose[:, 2] = (yaw + np.pi) % (2 * np.pi) - np.pi
        self.t += 1
        d = np.hypot(*(self.goal - self.pose[:, :2]).T)
        reward, terminated, reached = dclp_reward(d_prev, d, np.zeros(self.n_envs, bool))
        truncated = ~terminated & (self.t >= self.max_steps)
        final = self._obs()
        done = terminated | truncated
        if done.any():
            self._start(np.flatnonzero(done))
        return StepResult(self._obs(), reward, terminated, truncated, final, reached)


def tiny_stage(name: str = "tiny") -> Stage:
    return Stage(name, (0.1, 0.3), (0.1, 0.3), (0.1, 0.25), 1.0, (0.5, 1.0), (1.0, 2.0), (1.0, 3.0), (2.0, 4.0))


@pytest.fixture
def free_space_env():
    return FreeSpacePointEnv


@pytest.fixture
def tiny_curriculum():
    return CurriculumConfig(stages=(tiny_stage("a"), tiny_stage("b")), window_episodes=20)
