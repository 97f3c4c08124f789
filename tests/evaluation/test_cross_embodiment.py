"""Cross-embodiment episodes: the same seeded episodes for every planner, each fitting its body."""

import numpy as np

from cerlp_vln.evaluation.cross_embodiment import episodes_for, robot_with_lidar
from cerlp_vln.sim.world2d.world import BatchedWorld


def test_episodes_repeat_with_the_seed_and_start_collision_free():
    emb = robot_with_lidar("dmr4")              # the widest body: W = 1.0 m on 0.4 m length
    assert emb.lidar is not None and emb.lidar.fov_deg == 360.0
    a = episodes_for(emb, 2, seed=3, difficulty=0.5)
    b = episodes_for(emb, 2, seed=3, difficulty=0.5)
    for (wa, sa, ga), (wb, sb, gb) in zip(a, b):
        assert wa.name == wb.name and np.array_equal(sa, sb) and np.array_equal(ga, gb)
        sim = BatchedWorld([wa], 1, emb.lidar)
        res = sim.reset([0], 0, sa[None], ga[None], emb.body, emb.limits)
        assert not res.collided[0]
