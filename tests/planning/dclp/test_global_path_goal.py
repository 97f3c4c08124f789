"""DCLP's ``global_path`` option: the goal input is the lookahead point on DWA's A* path."""

import math

import numpy as np
import pytest

pytest.importorskip("torch")

from cerlp_vln.embodiment import load_embodiment  # noqa: E402
from cerlp_vln.planning import PlannerInput, make_planner  # noqa: E402
from cerlp_vln.geometry import lookahead_point  # noqa: E402
from cerlp_vln.scan import ScanGrid, scan_from_points  # noqa: E402


def test_lookahead_point_on_a_hand_made_path():
    # An L: (0, 0) -> (3, 0) -> (3, 3), points every 0.5 m. From (0.6, 0.1) the nearest point is
    # (0.5, 0); 2.0 m along from there is (2.5, 0); 3.0 m along is the corner's next leg, (3, 0.5).
    path = np.array([(x, 0.0) for x in np.arange(0.0, 3.01, 0.5)] + [(3.0, y) for y in np.arange(0.5, 3.01, 0.5)])
    p, window = lookahead_point(path, np.array([0.6, 0.1]), 2.0, 1.0)
    assert np.allclose(p, (2.5, 0.0))
    assert np.allclose(window, [(0.5, 0.0), (1.0, 0.0), (1.5, 0.0)])
    p, _ = lookahead_point(path, np.array([0.6, 0.1]), 3.0, 1.0)
    assert np.allclose(p, (3.0, 0.5))
    p, _ = lookahead_point(path, np.array([2.9, 2.0]), 5.0, 1.0)     # past the end: the last point
    assert np.allclose(p, (3.0, 3.0))


def _wall_input(emb, pose):
    # A wall across the straight line to the goal: x = 1.5, y in [-1.5, 1.5] (world frame, robot
    # at the origin facing +x, goal (4, 0)).
    grid = ScanGrid(360, 2 * math.pi, 0.05, 10.0)
    wall_world = np.stack([np.full(61, 1.5), np.linspace(-1.5, 1.5, 61)], 1)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = wall_world - pose[:2]
    wall_base = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], 1)
    g = np.array([4.0, 0.0]) - pose[:2]
    goal_base = np.array([c * g[0] + s * g[1], -s * g[0] + c * g[1]])
    return PlannerInput(scan_from_points(wall_base, grid), goal_base, 0.0, 0.0, emb.body, emb.limits, 0.1, pose)


def test_dclp_path_goal_goes_round_the_wall_as_dwa_path_does():
    emb = load_embodiment("jackal")
    pose = np.array([0.0, 0.0, 0.0])
    inp = _wall_input(emb, pose)
    plain = make_planner("dclp")
    assert np.allclose(plain.goal_input(inp), inp.goal_base)        # the option off: the goal itself
    follower = make_planner("dclp-path")
    local = follower.goal_input(inp)
    # The path leaves the straight line to pass an end of the wall (|y| > 1.5 + the half-width 0.25
    # at x = 1.5), so 2.0 m along it the point is off the x axis and within 2.0 m of the robot.
    assert abs(local[1]) > 0.5 and np.hypot(*local) <= 2.0 + 1e-6
    # DWA's local goal from the same scans with the same lookahead is the same point.
    dwa = make_planner("dwa", overrides=["global_path.lookahead_m=2.0"])
    dwa_local, _ = dwa.local_goal(inp, inp.scan.points_base())
    assert np.allclose(local, dwa_local)
    v, w = follower.command(inp)
    assert math.isfinite(v) and math.isfinite(w)
    follower.reset()                      # a new episode forgets the grid
    assert follower._follower._grid is None


def test_dclp_path_overrides_are_checked():
    from cerlp_vln.errors import ConfigError

    p = make_planner("dclp-path", overrides=["global_path.lookahead_m=1.0"])
    assert p.global_path.lookahead_m == 1.0
    with pytest.raises(ConfigError, match="global_path"):
        make_planner("dclp", overrides=["sim_time_s=1.0"])
