"""The DRL-DCLP reward (DCLP-FACTS sec. 5), by hand."""

import numpy as np
import pytest

from cerlp_vln.train.env import dclp_reward


def test_reward_progress_collision_goal():
    d_prev = np.array([2.0, 2.0, 0.3, 0.25])
    d = np.array([1.9, 2.1, 0.15, 0.1])
    collided = np.array([False, False, False, True])
    r, term, reached = dclp_reward(d_prev, d, collided)
    # 2 * 0.1 = 0.2 closer; 2 * -0.1 = -0.2 farther; 0.15 < 0.2 m -> +10; collision wins over goal -> -10.
    assert r == pytest.approx([0.2, -0.2, 10.0, -10.0])
    assert term.tolist() == [False, False, True, True]
    assert reached.tolist() == [False, False, True, False]
