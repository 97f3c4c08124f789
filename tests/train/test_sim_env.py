"""``SimVecEnv`` on the real 2D simulator: seeded episodes, the DCLP observation, the expert."""

import numpy as np
import pytest

from cerlp_vln.train.curriculum import load_curriculum
from cerlp_vln.train.env import GOAL_RADIUS_M
from cerlp_vln.train.sim_env import SimVecEnv


@pytest.fixture(scope="module")
def stage0():
    return load_curriculum().stages[0]


def _rollout(stage, seed, steps=30):
    env = SimVecEnv(4, seed=seed, n_worlds=3)
    env.set_stage(stage)
    obs = env.reset(seed)
    rng = np.random.default_rng(seed)
    out = [obs.ranges.copy()]
    rewards = []
    for _ in range(steps):
        res = env.step(rng.uniform(-1, 1, (4, 2)).astype(np.float32))
        out.append(res.obs.ranges.copy())
        rewards.append(res.reward.copy())
    return np.array(out), np.array(rewards), env


def test_seeded_rollouts_are_identical_and_seeds_differ(stage0):
    r1, w1, _ = _rollout(stage0, 3)
    r2, w2, _ = _rollout(stage0, 3)
    r3, _, _ = _rollout(stage0, 4)
    assert np.array_equal(r1, r2) and np.array_equal(w1, w2)
    assert not np.array_equal(r1[0], r3[0])


def test_observation_layout_and_episode_rules(stage0):
    env = SimVecEnv(4, seed=0, n_worlds=3)
    env.set_stage(stage0)
    obs = env.reset(0)
    assert obs.ranges.shape == (4, 90) and obs.body.shape == (4, 3) and obs.state.shape == (4, 8)
    assert not env.sim.collided.any()                       # starts leave room for the body
    # body = [L_front, L_rear, W/2] of the sampled stage-0 bodies; state[4:8] = the limits
    assert np.all((obs.body[:, :2] >= 0.1 - 1e-6) & (obs.body[:, :2] <= 0.3 + 1e-6))
    assert np.allclose(obs.state[:, 4:], env.sim.limits, atol=1e-6)
    # the goal distance in the state is the simulator's
    assert np.allclose(obs.state[:, 0], env.sim.dist, atol=1e-4)
    assert (obs.state[:, 0] > GOAL_RADIUS_M).all()


@pytest.mark.slow
def test_expert_reaches_goals_without_collisions(stage0):
    env = SimVecEnv(4, seed=5, n_worlds=4)
    env.set_stage(stage0)
    env.reset(5)
    reached = collided = 0
    for _ in range(400):
        res = env.step(env.expert_actions())
        reached += int(res.reached.sum())
        collided += int((res.terminated & ~res.reached).sum())
    # stage 0 (small bodies, v_max <= 1 m/s, easy worlds): the expert with the true map never collides
    # and finishes episodes (4 envs x 400 steps of 0.1 s; an episode is ~10-20 s)
    assert collided == 0 and reached >= 4
