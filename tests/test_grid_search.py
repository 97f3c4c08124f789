"""The shared grid search, worked by hand: corridors, diagonals, a wall, unreachable goals, regions."""

import math

import numpy as np
import pytest

from cerlp_vln import grid_search

SQ2 = math.sqrt(2.0)


def test_a_straight_corridor_costs_its_length():
    cost = np.ones((1, 11))
    assert grid_search.distance_to_region(cost, (0, 0), goal_at(cost, (10, 0)), 0.1) == pytest.approx(1.0)
    assert grid_search.cost_to_go(cost, (0, 0), 0.1)[0, 10] == pytest.approx(1.0)
    cells = grid_search.path_cells(cost, (0, 0), (10, 0))
    assert cells.tolist() == [[i, 0] for i in range(11)]


def test_a_diagonal_costs_sqrt2_per_step():
    cost = np.ones((5, 5))
    f = grid_search.cost_to_go(cost, (0, 0), 0.5)
    assert f[4, 4] == pytest.approx(4 * SQ2 * 0.5)
    assert f[4, 2] == pytest.approx((2 * SQ2 + 2) * 0.5)     # 2 diagonal then 2 straight steps
    assert grid_search.path_cells(cost, (0, 0), (4, 4)).tolist() == [[k, k] for k in range(5)]


def test_a_wall_forces_the_detour_through_its_gap():
    # Column i = 2 is a wall except its top cell (j = 4): from (0, 2) to (4, 2) the cheapest way
    # is four diagonals through (2, 4): 4 sqrt(2) instead of 4.
    cost = np.ones((5, 5))
    cost[:4, 2] = np.inf
    assert grid_search.distance_to_region(cost, (0, 2), goal_at(cost, (4, 2))) == pytest.approx(4 * SQ2)
    assert grid_search.cost_to_go(cost, (0, 2))[2, 4] == pytest.approx(4 * SQ2)
    cells = grid_search.path_cells(cost, (0, 2), (4, 2))
    assert cells.tolist() == [[0, 2], [1, 3], [2, 4], [3, 3], [4, 2]]


def test_entry_and_mean_models_differ_as_documented():
    # Costs 1, 3, 5 along a corridor: entering cells 1 and 2 costs 3 + 5 = 8; the mean model
    # charges (1 + 3) / 2 + (3 + 5) / 2 = 6.
    cost = np.array([[1.0, 3.0, 5.0]])
    assert grid_search.distance_to_region(cost, (0, 0), goal_at(cost, (2, 0))) == pytest.approx(8.0)
    assert grid_search.cost_to_go(cost, (0, 0))[0, 2] == pytest.approx(6.0)


def test_an_unreachable_goal_is_inf_or_none():
    cost = np.ones((5, 5))
    cost[:, 2] = np.inf                      # a full wall
    assert grid_search.distance_to_region(cost, (0, 0), goal_at(cost, (4, 4))) == math.inf
    assert grid_search.path_cells(cost, (0, 0), (4, 4)) is None
    f = grid_search.cost_to_go(cost, (0, 0))
    assert np.all(np.isinf(f[:, 2:])) and np.all(np.isfinite(f[:, :2]))


def test_the_nearest_cell_of_a_goal_region_counts_and_a_blocked_start_may_be_left():
    cost = np.ones((1, 10))
    cost[0, 0] = np.inf                      # the start itself is blocked: leaving it still works
    goal = np.zeros((1, 10), dtype=bool)
    goal[0, [3, 8]] = True
    assert grid_search.distance_to_region(cost, (0, 0), goal, 0.1) == pytest.approx(0.3)
    assert grid_search.distance_to_region(cost, (0, 0), np.zeros_like(goal), 0.1) == math.inf


def test_a_star_is_as_cheap_as_dijkstra_on_random_grids():
    rng = np.random.default_rng(0)
    for _ in range(20):
        cost = 1.0 + 50.0 * rng.random((30, 40)) ** 4
        s, g = tuple(rng.integers(0, 30, 2)), tuple(rng.integers(0, 30, 2))
        cells = grid_search.path_cells(cost, s, g)
        assert cells[0].tolist() == list(s) and cells[-1].tolist() == list(g)
        steps = np.abs(np.diff(cells, axis=0))
        assert steps.max() == 1                               # 8-connected, no jumps
        along = np.sum(np.where(steps.sum(1) == 2, SQ2, 1.0) * cost[cells[1:, 1], cells[1:, 0]])
        assert along == pytest.approx(grid_search.distance_to_region(cost, s, goal_at(cost, g)))


def test_the_mean_model_is_scikit_image_mcp_geometric():
    graph = pytest.importorskip("skimage.graph")
    rng = np.random.default_rng(1)
    cost = 1.0 + 9.0 * rng.random((25, 35))
    cost[rng.random(cost.shape) < 0.2] = np.inf
    cost[12, 17] = 1.0
    ours = grid_search.cost_to_go(cost, (17, 12), 0.05)
    theirs, _ = graph.MCP_Geometric(cost, sampling=(0.05, 0.05)).find_costs([(12, 17)])
    np.testing.assert_allclose(ours, theirs, rtol=1e-12)


def test_a_cell_off_the_grid_is_refused():
    with pytest.raises(ValueError, match="off the"):
        grid_search.path_cells(np.ones((3, 3)), (0, 0), (3, 0))
    with pytest.raises(ValueError, match="off the"):
        grid_search.cost_to_go(np.ones((3, 3)), (-1, 0))


def goal_at(cost: np.ndarray, ij) -> np.ndarray:
    """A goal mask of one cell (i, j)."""
    m = np.zeros(cost.shape, dtype=bool)
    m[ij[1], ij[0]] = True
    return m


def test_a_search_from_seeds_adds_each_seeds_own_cost():
    # A corridor of 11 cells: seeds at both ends, the left one 0.3 m "already driven".
    cost = np.ones((1, 11))
    start = np.full(cost.shape, np.inf)
    start[0, 0], start[0, 10] = 0.3, 0.0
    f = grid_search.distance_from(cost, start, 0.1)
    assert f[0, 0] == pytest.approx(0.3) and f[0, 10] == 0.0
    assert f[0, 2] == pytest.approx(0.5)          # 0.3 + 2 steps from the left
    assert f[0, 7] == pytest.approx(0.3)          # 3 steps from the right seed
    # One seed at 0: the single-start search, cell for cell.
    one = np.full(cost.shape, np.inf)
    one[0, 4] = 0.0
    np.testing.assert_allclose(grid_search.distance_from(cost, one, 0.1), grid_search.cost_to_go(cost, (4, 0), 0.1))
    with pytest.raises(ValueError, match="differ in shape"):
        grid_search.distance_from(cost, np.zeros((2, 2)), 0.1)
