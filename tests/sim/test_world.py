"""BatchedWorld against the plain-numpy step_reference, per-env bodies and resets."""

from __future__ import annotations

import numpy as np

from cerlp_vln.embodiment import Body, Lidar, Limits, Mount
from cerlp_vln.sim.world2d.reference import step_reference
from cerlp_vln.sim.world2d.world import BatchedWorld, beam_angles
from cerlp_vln.sim.world_spec import WorldSpec


def random_world(seed: int) -> WorldSpec:
    rng = np.random.default_rng(seed)
    return WorldSpec(np.c_[rng.uniform(-5, 5, (120, 2)), rng.uniform(0.05, 0.3, 120)],
                     np.c_[rng.uniform(-5, 5, (20, 2)), rng.uniform(0.05, 0.5, (20, 2)), rng.uniform(-3, 3, 20)])


def test_step_matches_reference_with_per_env_bodies_and_worlds():
    worlds = [random_world(0), random_world(1)]
    lidar = Lidar(beams=90, fov_deg=270.0, range_min=0.1, range_max=8.0, mount=Mount(x=0.1, y=0.05, yaw=0.2))
    n = 24
    sim = BatchedWorld(worlds, n, lidar)
    rng = np.random.default_rng(7)
    bodies = [Body(*rng.uniform(0.1, 0.5, 2), rng.uniform(0.2, 0.6), 0.3) for _ in range(n)]
    limits = [Limits(*rng.uniform(0.3, 2.0, 4)) for _ in range(n)]
    starts = np.c_[rng.uniform(-5, 5, (n, 2)), rng.uniform(-3, 3, n)]
    sim.reset(np.arange(n), np.arange(n) % 2, starts, rng.uniform(-5, 5, (n, 2)), bodies, limits)
    for _ in range(5):
        pose, vel = sim.pose.copy(), sim.vel.copy()
        v, w = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)
        got = sim.step(v, w)
        ref = step_reference(worlds, sim.env_world, pose, vel, v, w, sim.body, sim.limits, sim.dt_s, sim.goal,
                             beam_angles(lidar), sim.mount, lidar.range_min, lidar.range_max)
        np.testing.assert_allclose(got.pose, ref[1], atol=1e-12)
        np.testing.assert_allclose(got.velocity, ref[2], atol=1e-12)
        np.testing.assert_allclose(got.ranges, ref[0], atol=1e-5)
        np.testing.assert_array_equal(got.collided, ref[3])
        np.testing.assert_allclose(got.dist_to_goal, ref[4], atol=1e-12)
    assert got.ranges.dtype == np.float32 and got.ranges.shape == (n, 90)
    assert 0 < got.collided.sum() < n      # the world is dense enough for both outcomes


def test_inactive_envs_do_not_move_and_reset_is_per_env():
    sim = BatchedWorld([random_world(0)], 3, Lidar(beams=16))
    starts = np.array([[-9.0, -9.0, 0.0], [-9.0, 9.0, 0.0], [9.0, 9.0, 0.0]])
    sim.reset([0, 1, 2], 0, starts, np.zeros((3, 2)), Body(0.2, 0.2, 0.3, 0.3), Limits(1, 1, 5, 5))
    sim.active[1] = False
    sim.step(np.ones(3), np.zeros(3))
    np.testing.assert_array_equal(sim.pose[1], starts[1])
    assert sim.pose[0, 0] > -9.0
    sim.reset([0], 0, starts[:1], np.zeros((1, 2)), Body(0.2, 0.2, 0.3, 0.3), Limits(1, 1, 5, 5))
    np.testing.assert_array_equal(sim.pose[0], starts[0])
    assert sim.vel[0].tolist() == [0.0, 0.0] and sim.vel[2, 0] > 0
