"""Replay ring buffer: storage, wrap-around, batches with rebuilt points, save/load."""

import numpy as np

from cerlp_vln.train.env import Obs
from cerlp_vln.train.replay import ReplayBuffer


def _obs(n, value):
    return Obs(np.full((n, 90), value, np.float32), np.tile(np.float32([0.2, 0.1, 0.15]), (n, 1)),
               np.full((n, 8), value, np.float32))


def test_ring_buffer_wraps_and_batches_have_points():
    buf = ReplayBuffer(5, 90, seed=0)
    for k in range(3):                                   # 3 x 2 transitions into capacity 5
        buf.add(_obs(2, k), np.zeros((2, 2)), np.full(2, k), _obs(2, k + 0.5), np.zeros(2))
    assert len(buf) == 5 and buf.pos == 1
    # writes: slots 0,1 <- k=0; 2,3 <- k=1; 4,0 <- k=2 (slot 0 overwritten), so rewards [2, 0, 1, 1, 2]
    assert buf.rewards.tolist() == [2, 0, 1, 1, 2]
    b = buf.sample(16)
    assert b.points.shape == (16, 90, 6) and b.next_points.shape == (16, 90, 6)
    assert np.all(b.points[:, :, 2] == b.rewards[:, None])                  # d column = stored range
    assert np.all(b.next_points[:, :, 2] == b.rewards[:, None] + 0.5)
    assert np.allclose(b.points[:, :, 3:], [0.2, 0.1, 0.15])


def test_save_load_round_trip(tmp_path):
    buf = ReplayBuffer(8, 90, seed=1)
    buf.add(_obs(3, 1.0), np.ones((3, 2)), np.arange(3), _obs(3, 2.0), np.array([0, 1, 0]))
    buf.save(tmp_path / "r.npz")
    other = ReplayBuffer(8, 90, seed=99)
    other.load(tmp_path / "r.npz")
    assert len(other) == 3 and other.pos == 3
    assert np.array_equal(other.sample(4).rewards, buf.sample(4).rewards)    # sampler RNG restored too
