"""The privileged expert's navigation function: distance field and cost-to-go worked by hand."""

import math

import numpy as np

from cerlp_vln.sim.world_spec import WorldSpec
from cerlp_vln.train import expert


def _grid(circles=(), boxes=()):
    spec = WorldSpec(np.array(circles, float).reshape(-1, 3), np.array(boxes, float).reshape(-1, 5))
    # extra points span [0, 4] x [0, 4]; 1 m margin -> grid from (-1, -1)
    return expert.NavGrid(spec, np.array([[0.0, 0.0], [4.0, 4.0]]))


def test_distance_field_of_one_circle():
    g = _grid(circles=[(2.0, 2.0, 0.5)])
    # cell (3.0, 2.0): 1.0 m from the centre - 0.5 radius = 0.5 m; inside the circle: 0
    assert abs(float(g.clearance(np.array([3.0, 2.0]))) - 0.5) < 1e-5
    assert float(g.clearance(np.array([2.1, 2.0]))) == 0.0
    # far away it is capped at ESDF_CAP_M
    assert float(g.clearance(np.array([-0.9, -0.9]))) <= expert.ESDF_CAP_M


def test_distance_field_of_a_rotated_box():
    # a box of half sizes 1.0 x 0.1 rotated 90 deg: it spans y in [1, 3] at x = 2 +- 0.1
    g = _grid(boxes=[(2.0, 2.0, 1.0, 0.1, math.pi / 2)])
    assert abs(float(g.clearance(np.array([2.5, 2.0]))) - 0.4) < 1e-5    # 0.5 - 0.1
    assert abs(float(g.clearance(np.array([2.0, 3.5]))) - 0.5) < 1e-5    # beyond the end: 3.5 - 3.0


def test_cost_to_go_is_path_length_in_the_open_and_detours_around_a_wall():
    g = _grid()
    f = g.field(np.array([0.0, 0.0]), half_width_m=0.2)
    # straight along a grid axis: 3 m of free cells cost exactly 3 m; the diagonal (2, 2) costs 2 sqrt(2)
    ij = g.cell(np.array([3.0, 0.0]))
    assert abs(float(f[ij[1], ij[0]]) - 3.0) < 1e-4
    ij = g.cell(np.array([2.0, 2.0]))
    assert abs(float(f[ij[1], ij[0]]) - 2.0 * math.sqrt(2.0)) < 1e-4
    # a wall x = 2, y in [-1, 3.5] blocks the straight line from (4, 0) to (0, 0): the way round its
    # lower end (-1 - 0.2 half-width) is at least 2 hypot(2, 1.2) = 4.66 m > 4 m, and it stays
    # reachable (below REACHABLE_MAX: no cell inside the half-width band is crossed)
    g2 = _grid(boxes=[(2.0, 1.25, 0.05, 2.25, 0.0)])
    f2 = g2.field(np.array([0.0, 0.0]), half_width_m=0.2)
    ij = g2.cell(np.array([4.0, 0.0]))
    assert 4.66 < float(f2[ij[1], ij[0]]) < expert.REACHABLE_MAX
