"""DWA: within limits, the rectangular footprint along the arcs, goal-seeking, global path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.embodiment import Body, Lidar, Limits
from cerlp_vln.geometry import se2_to_base
from cerlp_vln.planning import PlannerInput, list_planners, make_planner
from cerlp_vln.planning.dwa.rollout import rollout
from cerlp_vln.planning.global_path import GlobalPathCfg, Costmap
from cerlp_vln.scan import ScanGrid, scan_from_points
from cerlp_vln.sim.world2d.world import BatchedWorld
from cerlp_vln.sim.world_spec import WorldSpec

GRID = ScanGrid(360, 2 * math.pi, 0.05, 10.0)
BODY = Body(0.21, 0.21, 0.5, 0.4)
LIMITS = Limits(0.5, 1.57, 3.0, 3.0)


def inp(points, goal=(3.0, 0.0), v=0.0, w=0.0, pose=None, body=BODY, limits=LIMITS):
    return PlannerInput(scan_from_points(np.asarray(points, dtype=float).reshape(-1, 2), GRID),
                        np.array(goal), v, w, body, limits, 0.1, None if pose is None else np.array(pose))


def test_registered_and_commands_within_limits():
    assert "dwa" in list_planners()
    p = make_planner("dwa")
    rng = np.random.default_rng(0)
    for _ in range(10):
        v0, w0 = rng.uniform(-0.5, 0.5), rng.uniform(-1.5, 1.5)
        v, w = p.command(inp(rng.uniform(-3, 3, (50, 2)), goal=rng.uniform(-3, 3, 2), v=v0, w=w0))
        assert abs(v) <= LIMITS.v_max and abs(w) <= LIMITS.w_max
        # One control period's acceleration window: |dv| <= 3 * 0.1, |dw| <= 3 * 0.1.
        assert abs(v - v0) <= 0.3 + 1e-9 and abs(w - w0) <= 0.3 + 1e-9


def test_drives_at_an_open_goal_and_accelerates():
    p = make_planner("dwa", overrides=["global_path.enabled=false"])
    v, w = p.command(inp(np.zeros((0, 2)), goal=(3.0, 0.0)))
    assert v == pytest.approx(0.3) and abs(w) < 0.05     # a_v dt = 0.3 from rest, straight on


def test_rollout_checks_the_rectangle_not_a_circle():
    # A point 0.3 m to the left of the drive centre: outside the 0.25 half width, inside the
    # 0.326 m circumscribed circle (sqrt(0.21^2 + 0.25^2)). Driving straight is clear for the rectangle.
    pts = np.array([[0.0, 0.3]])
    traj = np.zeros((1, 5, 3))
    hit = np.zeros(1, dtype=np.int64)
    clear = np.zeros(1)
    rollout(pts, 0.0, 0.0, np.array([[0.0, 0.0]]), 1.0, 1.0, 0.1, 5, 0.21, 0.21, 0.25, 0.0, traj, hit, clear)
    assert hit[0] == -1 and clear[0] == pytest.approx(0.05)
    # Turning on the spot swings the corner (0.21, 0.25) through the point: collision.
    rollout(pts, 0.0, 0.0, np.array([[0.0, 1.5]]), 3.0, 3.0, 0.1, 10, 0.21, 0.21, 0.25, 0.0, traj[:, :1].repeat(10, 1), hit, clear)
    assert hit[0] >= 0


def test_stops_before_a_wall_instead_of_hitting_it():
    wall = np.c_[np.full(41, 0.6), np.linspace(-2, 2, 41)]          # 0.39 m ahead of the front edge
    p = make_planner("dwa", overrides=["global_path.enabled=false"])
    v, w = p.command(inp(wall, goal=(3.0, 0.0), v=0.5))
    assert v < 0.5                                                   # it brakes
    # Closed loop in the 2D simulator: a wall 8 m wide across the way (face at x = 2.0), the goal
    # behind it at (4, 0), 6 s from rest at (0, 0) facing it. The footprint must never touch the
    # wall (the simulator's exact rectangle test at every 0.1 s step) and end in front of it.
    face_x = 2.0
    sim = BatchedWorld([WorldSpec(boxes=[[face_x + 0.05, 0.0, 0.05, 4.0, 0.0]])], 1,
                       Lidar(beams=360, fov_deg=360.0, range_min=0.05, range_max=10.0))
    goal = np.array([4.0, 0.0])
    res = sim.reset([0], 0, np.zeros((1, 3)), goal[None], BODY, LIMITS)
    p.reset()
    front_x = []
    for _ in range(60):
        pose = res.pose[0].copy()
        v, w = p.command(PlannerInput(sim.scan(0), se2_to_base(pose, goal), float(res.velocity[0, 0]),
                                      float(res.velocity[0, 1]), BODY, LIMITS, sim.dt_s, pose))
        res = sim.step(np.array([v]), np.array([w]))
        assert not res.collided[0]
        c, s_ = math.cos(res.pose[0, 2]), math.sin(res.pose[0, 2])
        front_x.append(res.pose[0, 0] + max(BODY.l_front * c, -BODY.l_rear * c)
                       + BODY.width / 2 * abs(s_))                      # the footprint's largest x
    assert max(front_x) < face_x
    assert front_x[-1] > face_x - 0.5          # it did drive up to the wall (not a robot that never moved)
    assert abs(res.velocity[0, 0]) < 0.05      # and it is not still running into it


def test_global_path_goes_around_a_wall():
    # A wall across x = 1.5 from y = -1 to 3: the path from (0, 0) to (3, 0) must pass below y = -1.
    grid = Costmap(GlobalPathCfg(resolution_m=0.05, margin_m=3.0), np.zeros(2), np.array([3.0, 0.0]), 0.25)
    grid.update(np.c_[np.full(81, 1.5), np.linspace(-1, 3, 81)])
    path = grid.plan(np.zeros(2), np.array([3.0, 0.0]))
    near_wall = path[np.abs(path[:, 0] - 1.5) < 0.05]
    assert np.all(near_wall[:, 1] < -1.0 - 0.25)     # clear of the wall end by at least the half width
    assert np.hypot(*(path[-1] - [3.0, 0.0])) < 0.05


def test_a_person_who_walked_by_leaves_no_trail_on_the_global_path_grid():
    # A hit at (2, 0), then beams from the robot at the origin that pass through it to a wall at
    # x = 4: the cell is freed (ray-trace clearing) and the wall's cells are marked. With
    # clear_free off the first hit stays for the episode.
    for clear in (True, False):
        grid = Costmap(GlobalPathCfg(margin_m=5.0, clear_free=clear), np.zeros(2), np.array([4.0, 0.0]), 0.25)
        grid.update(np.array([[2.0, 0.0]]), np.zeros(2))
        ij = tuple(grid.cell(np.array([2.0, 0.0])))
        assert grid.occ[ij[1], ij[0]]
        wall = np.c_[np.full(21, 4.0), np.linspace(-0.5, 0.5, 21)]
        grid.update(wall, np.zeros(2))
        assert grid.occ[ij[1], ij[0]] == (not clear)
        w = grid.cell(wall)
        assert grid.occ[w[:, 1], w[:, 0]].all()


def test_clearing_frees_what_a_camera_saw_and_keeps_what_it_never_saw_through():
    # A person stood at (1, 0) and a low box lies at (0.33, 0.44), both marked. Then beams pass
    # through both to a wall at x = 3 and to (3, 4): a camera sees the first along the beam only
    # beyond 0.6 m (seen_from), the second beyond 1.0 m. The person's cell, 1 m along, is freed;
    # the box, 0.55 m along its beam, where no camera looked, stays.
    grid = Costmap(GlobalPathCfg(margin_m=5.0, clear_free=True), np.zeros(2), np.array([4.0, 0.0]), 0.25)
    person, box = np.array([1.0, 0.0]), np.array([0.33, 0.44])
    grid.update(np.stack([person, box]), np.zeros(2))
    cell = lambda xy: tuple(grid.cell(xy))[::-1]          # noqa: E731 ((j, i) index of occ)
    assert grid.occ[cell(person)] and grid.occ[cell(box)]
    beams = np.array([[3.0, 0.0], [3.0, 4.0]])
    grid.update(beams, np.zeros(2), clear_from_m=np.array([0.6, 1.0]))
    assert not grid.occ[cell(person)] and grid.occ[cell(box)]
    grid.update(beams, np.zeros(2), clear_from_m=np.array([np.inf, 0.0]))   # seen from the robot on: freed
    assert not grid.occ[cell(box)]


def test_the_planner_input_gives_seen_from_for_the_bins_that_saw_something():
    # hits_seen_from_m: seen_from_m of the bins scan.points_base() holds, in its order.
    from cerlp_vln.scan import Scan, ScanGrid

    grid = ScanGrid(bins=4, range_max=10.0)
    ranges = np.array([10.0, 2.0, 10.0, 3.0], dtype=np.float32)
    pin = PlannerInput(Scan(grid, ranges), np.array([1.0, 0.0]), 0.0, 0.0, Body(0.2, 0.2, 0.4, 0.5),
                       Limits(0.5, 1.0, 1.0, 2.0), seen_from_m=np.array([9.0, 0.5, 9.0, 0.7]))
    np.testing.assert_array_equal(pin.hits_seen_from_m(), [0.5, 0.7])
    assert len(pin.scan.points_base()) == 2


def test_the_obstacle_distance_field_is_the_distance_to_the_nearest_marked_cell():
    rng = np.random.default_rng(4)
    grid = Costmap(GlobalPathCfg(margin_m=1.0), np.zeros(2), np.array([2.0, 1.0]), 0.2)
    grid.update(rng.uniform([-1, -1], [3, 2], (40, 2)))
    jj, ii = np.nonzero(grid.occ)
    cj, ci = np.mgrid[:grid.ny, :grid.nx]
    brute = np.min(np.hypot(ci[..., None] - ii, cj[..., None] - jj), axis=-1) * grid.cfg.resolution_m
    np.testing.assert_allclose(grid.obst_d, brute, atol=1e-5)


def test_adaptive_padding_lets_the_robot_through_a_tight_corridor():
    # Walls 0.01 m beside each flank (half width 0.25 -> walls at y = +-0.26), shorter than the 0.02 m
    # padding: with fixed padding every rollout "collides" at once; shrunk to half the 0.01 m
    # clearance, driving straight on is clear.
    xs = np.linspace(-0.6, 2.5, 63)
    pts = np.concatenate([np.c_[xs, np.full(63, 0.26)], np.c_[xs, np.full(63, -0.26)]])
    fixed = make_planner("dwa", overrides=["global_path.enabled=false", "adaptive_padding=false"])
    adaptive = make_planner("dwa", overrides=["global_path.enabled=false", "adaptive_padding=true"])
    v_fixed, _ = fixed.command(inp(pts, goal=(3.0, 0.0), v=0.2))
    v_adapt, w_adapt = adaptive.command(inp(pts, goal=(3.0, 0.0), v=0.2))
    assert v_fixed <= 0.0 and fixed.last_shares == {"escape": 1.0}
    assert v_adapt > 0.2 and abs(w_adapt) < 0.05


def test_backs_out_when_only_standing_still_is_admissible():
    # At rest with a wall 0.005 m beyond the front edge (x = 0.215): forward arcs hit it, turning on
    # the spot swings the front corners (radius sqrt(0.21^2 + 0.25^2) = 0.33) into it, stopping is a
    # local minimum. The planner backs up at escape_v_mps (-0.2, within the -0.3 window) and keeps
    # backing for escape_time_s.
    wall = np.c_[np.full(81, 0.215), np.linspace(-2, 2, 81)]
    p = make_planner("dwa", overrides=["global_path.enabled=false"])
    v, _ = p.command(inp(wall, goal=(3.0, 0.0)))
    assert v == pytest.approx(-0.2) and p.last_shares == {"escape": 1.0}
    v2, _ = p.command(inp(wall + [0.02, 0.0], goal=(3.0, 0.0), v=-0.2))   # backed up 0.02 m
    assert v2 < 0.0


def test_stops_at_the_goal():
    p = make_planner("dwa", overrides=["global_path.enabled=false"])
    assert p.command(inp(np.zeros((0, 2)), goal=(0.05, 0.0), v=0.5, w=0.2)) == pytest.approx((0.2, 0.0))


def test_rotate_shim_turns_towards_a_goal_behind():
    # Goal straight behind and a little to the left (bearing ~ +170 deg > 1.57): with the shim on,
    # turn left on the spot (w limited to a_w dt = 0.3 from rest); with it off, DWA may not turn.
    p = make_planner("dwa", overrides=["global_path.enabled=false", "rotate_shim_rad=1.57"])
    assert p.command(inp(np.zeros((0, 2)), goal=(-2.0, 0.35))) == pytest.approx((0.0, 0.3))
    assert p.last_shares == {"rotate": 1.0}
