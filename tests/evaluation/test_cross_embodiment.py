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


def test_room_episodes_come_from_the_evaluation_rooms_never_the_training_ones():
    from cerlp_vln.train.sim_env import EVAL_ROOMS, ROOM_SEED0

    emb = robot_with_lidar("dmr1")
    eps = episodes_for(emb, 3, seed=5, difficulty=0.5, worlds="rooms")
    for world, start, goal in eps:
        room_seed = int(world.name.rsplit("_", 1)[1])
        assert world.name.startswith("room_") and 0 <= room_seed < EVAL_ROOMS < ROOM_SEED0
        assert len(world.boxes) > 4                         # walls and furniture
        sim = BatchedWorld([world], 1, emb.lidar)
        res = sim.reset([0], 0, start[None], goal[None], emb.body, emb.limits)
        assert not res.collided[0] and np.hypot(*(goal - start[:2])) > 0.5


def test_people_in_the_table_are_seeded_by_the_episode_and_keep_off_the_start():
    from cerlp_vln.evaluation.cross_embodiment import crowd_for, run_robot

    emb = robot_with_lidar("jackal")
    (world, start, goal), = episodes_for(emb, 1, seed=2, difficulty=0.5)
    a = crowd_for(world, start, goal, 2, "yielding", [2, 0, 17])
    b = crowd_for(world, start, goal, 2, "yielding", [2, 0, 17])
    assert len(a) == 2 and all(p.yields for p in a.people)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert np.all(np.hypot(*(a.positions(0.0) - start[:2]).T) >= 1.0)
    assert crowd_for(world, start, goal, 0, "yielding", [2, 0, 17]) is None
    cell = run_robot("jackal", "dclp", 1, 2, 0.5, pedestrians=2)
    (row,) = cell["episodes"]
    assert row["pedestrians"] == 2 and cell["pedestrian_behaviour"] == "yielding"
    assert cell["collision_person"] == float(row["hit"] == "person")
