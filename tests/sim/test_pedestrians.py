"""Moving people (sim.pedestrians) in the batched 2D world: trajectories, scans, collisions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.embodiment import Body, Lidar, Limits
from cerlp_vln.sim.pedestrians import (PERSON_RADIUS_M, SCENARIOS, Crowd, CrowdBatch, FreeGrid, Pedestrian,
                                       random_walkers, scenario_crowd, scenario_pedestrian)
from cerlp_vln.sim.shortest_path import clearance_m
from cerlp_vln.sim.world2d.reference import positions_reference, ray_cast_reference, step_reference
from cerlp_vln.sim.world2d.world import BatchedWorld, beam_angles
from cerlp_vln.sim.world_spec import WorldSpec
from cerlp_vln.sim.yielding import BACK_OFF_S, PATIENCE_S, YIELD_GAP_M

BODY = Body(0.2, 0.2, 0.4, 0.3)
LIMITS = Limits(1.0, 1.5, 2.0, 3.0)


def test_a_person_stands_walks_and_stops_or_turns_back():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    once = Crowd((Pedestrian(path, speed_mps=1.0, start_s=1.0),))
    np.testing.assert_allclose(once.positions(0.0), [[0.0, 0.0]])       # waits at the first waypoint
    np.testing.assert_allclose(once.positions(1.0), [[0.0, 0.0]])
    np.testing.assert_allclose(once.positions(2.5), [[1.5, 0.0]])
    np.testing.assert_allclose(once.positions(3.5), [[2.0, 0.5]])       # round the corner
    np.testing.assert_allclose(once.positions(60.0), [[2.0, 1.0]])      # and stays at the end
    both = Crowd((Pedestrian(path, speed_mps=1.0, back_and_forth=True),))
    np.testing.assert_allclose(both.positions(4.0), [[2.0, 0.0]])       # 3 m out, 1 m back
    np.testing.assert_allclose(both.positions(6.5), [[0.5, 0.0]])
    np.testing.assert_allclose(both.positions(6.0), both.positions(12.0))   # period 6 s
    standing = Crowd((Pedestrian([[1.0, 2.0]]),))
    np.testing.assert_allclose(standing.circles(5.0), [[1.0, 2.0, standing.people[0].radius_m]])


def test_bad_people_are_refused():
    with pytest.raises(ValueError, match="waypoints"):
        Pedestrian(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="speed_mps"):
        Pedestrian([[0.0, 0.0]], speed_mps=-1.0)


def _standing_robot(crowd: Crowd, world: WorldSpec | None = None, beams: int = 720):
    sim = BatchedWorld([world or WorldSpec(circles=[[30.0, 30.0, 0.1]])], 1,
                       Lidar(beams=beams, fov_deg=360.0, range_min=0.05, range_max=10.0))
    sim.reset([0], 0, np.zeros((1, 3)), np.array([[5.0, 0.0]]), BODY, LIMITS, crowd)
    return sim


def test_a_person_crossing_in_front_is_seen_where_they_are_at_that_tick():
    person = Pedestrian([[2.0, -3.0], [2.0, 3.0]], speed_mps=1.0, radius_m=0.25)
    sim = _standing_robot(Crowd((person,)))
    ang = beam_angles(sim.lidar)
    for tick in range(1, 61):
        res = sim.step(np.zeros(1), np.zeros(1))
        y = -3.0 + 0.1 * tick                      # where the person is after ``tick`` periods
        k = int(np.argmin(np.abs(np.angle(np.exp(1j * (ang - math.atan2(y, 2.0)))))))
        expected = ray_cast_reference(WorldSpec(circles=[[2.0, y, 0.25]]), np.zeros(2),
                                      np.array([[math.cos(ang[k]), math.sin(ang[k])]]))[0]
        assert res.ranges[0, k] == pytest.approx(min(expected, 10.0), abs=1e-5), tick
        np.testing.assert_allclose(sim.people(0), [[2.0, y, 0.25]], atol=1e-12)
    # Behind the robot (bearing 180 deg) nothing was ever there.
    assert res.ranges[0, int(np.argmin(np.abs(np.abs(ang) - math.pi)))] == 10.0


def test_a_person_walking_into_a_standing_robot_is_a_collision_with_a_person_at_the_first_contact():
    # The robot's front face is at x = 0.2; a person of radius 0.25 walking from x = 2 at 1 m/s
    # touches it when its centre reaches x = 0.45, after 1.55 s (tick 16 at 0.1 s).
    sim = _standing_robot(Crowd((Pedestrian([[2.0, 0.0], [-2.0, 0.0]], speed_mps=1.0, radius_m=0.25),)))
    hits = []
    for tick in range(1, 30):
        res = sim.step(np.zeros(1), np.zeros(1))
        hits.append((tick, bool(res.collided[0]), bool(res.collided_person[0])))
    first = next(t for t, c, _ in hits if c)
    assert first == 16
    assert all(p == c for _, c, p in hits)          # every contact here is with the person
    np.testing.assert_array_equal(sim.pose[0], [0.0, 0.0, 0.0])


def test_a_yielding_person_waits_for_a_standing_robot_and_walks_on_when_it_has_gone():
    # The same walk as above, by a person who yields: it stops short of the robot's front face
    # (x = 0.2) by about the gap, never touches it, and walks on once the robot is out of its way.
    walk = Crowd((Pedestrian([[2.0, 0.0], [-2.0, 0.0]], speed_mps=1.0, radius_m=0.25, yields=True),))
    sim = _standing_robot(walk)
    for _ in range(40):
        res = sim.step(np.zeros(1), np.zeros(1))
        assert not res.collided[0]
    x_stop = sim.people(0)[0, 0]
    assert 0.2 + 0.25 < x_stop <= 0.2 + 0.25 + YIELD_GAP_M + 0.1 + 1e-9
    assert sim.crowds.lag_s[0, 0] > 0.0
    sim.pose[0] = [0.0, 1.5, 0.0]          # the robot is taken out of the way
    sim.step(np.zeros(1), np.zeros(1))
    assert sim.people(0)[0, 0] < x_stop - 0.05
    assert walk.with_behaviour("blind").people[0].yields is False


def test_a_yielding_person_gives_way_after_its_patience_and_comes_back():
    # A robot that stays put in the person's way: the person waits PATIENCE_S, walks back the way it
    # came for BACK_OFF_S (at its own speed), then walks up again and waits again; it never touches it.
    # (It starts 4.05 m out so that its stops fall clear of the gap's edge.)
    sim = _standing_robot(Crowd((Pedestrian([[4.05, 0.0], [-2.0, 0.0]], speed_mps=1.0, radius_m=0.25, yields=True),)))
    xs = []
    for _ in range(120):
        res = sim.step(np.zeros(1), np.zeros(1))
        assert not res.collided[0]
        xs.append(sim.people(0)[0, 0])
    xs = np.array(xs)
    stopped = int(np.argmax(np.abs(np.diff(xs)) < 1e-9))   # the first period it waited
    x_stop = xs[stopped]
    waited = int(np.argmax(np.diff(xs[stopped:]) > 1e-9))   # periods until it first walked back
    assert waited * sim.dt_s == pytest.approx(PATIENCE_S, abs=sim.dt_s + 1e-9)
    furthest = xs[stopped:].max()
    assert furthest == pytest.approx(x_stop + BACK_OFF_S * 1.0, abs=0.11)   # 2 m back at 1 m/s
    later = xs[stopped + waited + int(BACK_OFF_S / sim.dt_s) + 5:]
    assert later.min() == pytest.approx(x_stop, abs=0.11)                 # up to the robot again


def test_a_person_giving_way_does_not_back_into_a_robot_behind_it():
    # It waits for the robot at the origin, then gives way; as it starts to walk back the robot
    # is moved behind it (x = 1.5, rear face at 1.3): it backs off only to the gap, then stands.
    sim = _standing_robot(Crowd((Pedestrian([[4.05, 0.0], [-2.0, 0.0]], speed_mps=1.0, radius_m=0.25, yields=True),)))
    while sim.crowds.retreat_s[0, 0] == 0.0:
        sim.step(np.zeros(1), np.zeros(1))
    sim.pose[0] = [1.5, 0.0, 0.0]
    for _ in range(int(BACK_OFF_S / sim.dt_s) + 5):
        res = sim.step(np.zeros(1), np.zeros(1))
        assert not res.collided[0]
        assert sim.people(0)[0, 0] + 0.25 + YIELD_GAP_M <= 1.3 + 0.1 + 1e-9


def test_the_expert_foresees_yielding_people_waiting_and_walking_back():
    # CrowdBatch.ahead, made while the person waits, says where the 2D world then puts it when the
    # robot stays put: standing out its patience, walking back, walking on.
    sim = _standing_robot(Crowd((Pedestrian([[2.05, 0.0], [-2.0, 0.0]], speed_mps=1.0, radius_m=0.25, yields=True),)))
    for _ in range(20):
        sim.step(np.zeros(1), np.zeros(1))
    assert sim.crowds.wait_s[0, 0] > 0.0
    ahead = sim.crowds.ahead(sim.time_s, 40, sim.dt_s)
    for k in range(40):
        sim.step(np.zeros(1), np.zeros(1))
        np.testing.assert_allclose(ahead[0, k, 0], sim.people(0)[0], atol=1e-9, err_msg=f"period {k + 1}")


def test_the_people_kernel_matches_the_numpy_reference():
    rng = np.random.default_rng(8)
    crowds = [Crowd(tuple(Pedestrian(np.cumsum(rng.uniform(-1, 1, (int(rng.integers(1, 9)), 2)), 0),
                                     float(rng.uniform(0.2, 2.0)), 0.27, float(rng.uniform(0, 3)), bool(rng.random() < 0.5))
                          for _ in range(int(rng.integers(0, 5))))) for _ in range(16)]
    batch = CrowdBatch(16)
    batch.set(np.arange(16), crowds)
    batch.lag_s[:] = rng.uniform(0, 2, batch.lag_s.shape)
    for t in (0.0, 0.7, 3.3, 11.0, 47.9):
        ts = np.full(16, t) + rng.uniform(0, 1, 16)
        got = batch.circles(ts)
        ref = positions_reference(batch.waypoints, batch.arc_m, batch.params, ts, batch.lag_s)
        np.testing.assert_allclose(got[..., :2], ref, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(got[..., 2], batch.params[..., 3])


def test_the_scene_is_not_a_person():
    sim = _standing_robot(Crowd(()), WorldSpec(circles=[[0.3, 0.0, 0.2]]))
    res = sim.step(np.zeros(1), np.zeros(1))
    assert res.collided[0] and not res.collided_person[0]


@pytest.mark.parametrize("fov_deg", [270.0, 360.0])     # 360: a person's beams wrap round beam 0
def test_batched_world_with_people_matches_the_reference(fov_deg):
    rng = np.random.default_rng(3)
    worlds = [WorldSpec(np.c_[rng.uniform(-5, 5, (40, 2)), rng.uniform(0.1, 0.3, 40)]) for _ in range(2)]
    n = 12
    lidar = Lidar(beams=120, fov_deg=fov_deg, range_min=0.1, range_max=8.0)
    sim = BatchedWorld(worlds, n, lidar)
    crowds = [random_walkers(worlds[e % 2], e % 4, np.random.default_rng([5, e]), bounds=(-5, -5, 5, 5),
                             speed_mps=(1.0, 2.0)) for e in range(n)]
    starts = np.c_[rng.uniform(-4, 4, (n, 2)), rng.uniform(-3, 3, n)]
    sim.reset(np.arange(n), np.arange(n) % 2, starts, np.zeros((n, 2)), BODY, LIMITS, crowds)
    person_hits = 0
    for _ in range(40):
        pose, vel = sim.pose.copy(), sim.vel.copy()
        v, w = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        got = sim.step(v, w)
        ped = np.stack([np.pad(c.circles(sim.time_s[e]), ((0, 3 - len(c)), (0, 0))) for e, c in enumerate(crowds)])
        ref = step_reference(worlds, sim.env_world, pose, vel, v, w, sim.body, sim.limits, sim.dt_s, sim.goal,
                             beam_angles(lidar), sim.mount, lidar.range_min, lidar.range_max, ped)
        on = sim.active.copy()           # an env that collided stops (as in an evaluation)
        np.testing.assert_allclose(got.ranges[on], ref[0][on], atol=1e-5)
        np.testing.assert_array_equal(got.collided[on], ref[3][on])
        np.testing.assert_array_equal(got.collided_person[on], ref[5][on])
        person_hits += int(got.collided_person[on].sum())
        sim.active &= ~got.collided
    assert [len(c) for c in crowds[:4]] == [0, 1, 2, 3]
    assert person_hits > 0             # the people were in the way at least once


def test_a_reset_without_people_clears_them():
    sim = _standing_robot(Crowd((Pedestrian([[0.3, 0.0]]),)))
    assert sim.step(np.zeros(1), np.zeros(1)).collided_person[0]
    sim.reset([0], 0, np.zeros((1, 3)), np.array([[5.0, 0.0]]), BODY, LIMITS)
    assert len(sim.people(0)) == 0 and not sim.step(np.zeros(1), np.zeros(1)).collided[0]


def _furnished() -> WorldSpec:
    walls = [[0.0, -4.0, 5.0, 0.05, 0.0], [0.0, 4.0, 5.0, 0.05, 0.0], [-5.0, 0.0, 0.05, 4.0, 0.0],
             [5.0, 0.0, 0.05, 4.0, 0.0], [2.5, 0.8, 0.4, 0.6, 0.3]]
    return WorldSpec(circles=[[-2.0, 2.0, 0.4], [1.0, -2.0, 0.5]], boxes=walls)


def test_random_walkers_are_seeded_and_walk_around_the_furniture():
    world = _furnished()
    a = random_walkers(world, 4, np.random.default_rng(11), keep_clear=[(-4.0, 0.0, 1.5)])
    b = random_walkers(world, 4, np.random.default_rng(11), keep_clear=[(-4.0, 0.0, 1.5)])
    c = random_walkers(world, 4, np.random.default_rng(12), keep_clear=[(-4.0, 0.0, 1.5)])
    assert len(a) == 4
    for t in (0.0, 3.3, 17.0):
        np.testing.assert_array_equal(a.positions(t), b.positions(t))
    assert not np.allclose(a.positions(5.0), c.positions(5.0))
    assert np.all(np.hypot(a.positions(0.0)[:, 0] + 4.0, a.positions(0.0)[:, 1]) >= 1.5)
    ts = np.arange(0.0, 60.0, 0.1)
    track = np.concatenate([a.positions(t) for t in ts])
    # The walks keep a person's radius clear of everything (to within the A* grid's 0.1 m cells).
    assert clearance_m(world, track).min() >= a.people[0].radius_m - 0.05
    # A clearance grid built once (training draws many crowds per world) gives the same walks.
    grid = FreeGrid(world, PERSON_RADIUS_M)
    d = random_walkers(world, 4, np.random.default_rng(11), keep_clear=[(-4.0, 0.0, 1.5)], grid=grid)
    np.testing.assert_array_equal(a.positions(5.0), d.positions(5.0))


@pytest.mark.parametrize("kind", SCENARIOS)
def test_scenarios_put_a_person_in_the_robots_way(kind):
    world = _furnished()
    start = (-4.0, 0.0, 0.0)
    person = scenario_pedestrian(kind, world, start, np.random.default_rng(2))
    assert person is not None
    crowd = Crowd((person,))
    track = np.concatenate([crowd.positions(t) for t in np.arange(0.0, 20.0, 0.1)])
    ahead = track[:, 0] - start[0]
    assert np.any((ahead > 0.5) & (np.abs(track[:, 1]) < 1.0)), "never crosses the way ahead"
    if kind == "emerging":      # unseen from the start until it moves: behind a wall, or out of view
        p0 = crowd.positions(0.0)[0]
        rel = p0 - np.array(start[:2])
        d = np.hypot(*rel)
        hit = ray_cast_reference(world, np.array(start[:2]), (rel / d)[None])[0]
        off_axis = abs(math.degrees(math.atan2(rel[1], rel[0])))
        assert (hit < d - person.radius_m or off_axis > 70) and person.start_s >= 1.0


def test_scenario_crowd_is_reproducible():
    world = _furnished()
    a = scenario_crowd(world, (-4.0, 0.0, 0.0), 3, seed=[7, 1])
    b = scenario_crowd(world, (-4.0, 0.0, 0.0), 3, seed=[7, 1])
    assert len(a) == 3
    np.testing.assert_array_equal(a.positions(4.2), b.positions(4.2))
