"""The occupancy grid from a hand-made scan sequence: a corridor with walls at y = +-0.5 m, a back
wall at x = -0.5 m, open at x = 4 m, driven along its axis."""

from __future__ import annotations

import math

import numpy as np

from cerlp_vln.mapping.frontiers import find_frontiers
from cerlp_vln.mapping.occupancy import OccupancyConfig, OccupancyGrid
from cerlp_vln.scan import Scan, ScanGrid

GRID = ScanGrid(360, 2 * math.pi, 0.05, 10.0)
HALF_WIDTH_M, BACK_X_M, OPEN_X_M = 0.5, -0.5, 4.0


def corridor_scan(x0: float) -> Scan:
    """Ranges from (x0, 0), heading +x, to the corridor's walls (range_max where a beam leaves it)."""
    a = GRID.angles()
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = np.where(np.abs(s) > 1e-9, HALF_WIDTH_M / np.abs(s), np.inf)
        t_back = np.where(c < -1e-9, (BACK_X_M - x0) / c, np.inf)
    t = np.minimum(t_side, t_back)
    x_hit = x0 + t * c
    t = np.where(x_hit > OPEN_X_M, GRID.range_max, t)      # passes the open end: no return
    return Scan(GRID, np.minimum(t, GRID.range_max).astype(np.float32))


def corridor_grid() -> OccupancyGrid:
    grid = OccupancyGrid(OccupancyConfig(resolution_m=0.05, size_m=16.0, no_return_free_m=2.0), np.zeros(2))
    for x0 in (0.0, 0.5, 1.0, 1.5):
        grid.integrate(corridor_scan(x0), np.array([x0, 0.0, 0.0]))
    return grid


def at(grid: OccupancyGrid, mask: np.ndarray, x: float, y: float) -> bool:
    i, j = grid.cell([x, y])
    return bool(mask[j, i])


def test_corridor_free_inside_walls_occupied_outside_unknown():
    grid = corridor_grid()
    free, occ, unknown = grid.free(), grid.occupied(), grid.unknown()
    for x in (0.0, 1.0, 2.0, 3.0):              # along the axis, up to the open end: free
        assert at(grid, free, x, 0.0) and at(grid, free, x, 0.3)
    for x in (0.2, 1.0, 2.0):                   # the walls (cells just beyond +-0.5 m hold the returns)
        assert at(grid, occ, x, 0.52) and at(grid, occ, x, -0.52)
    assert at(grid, occ, -0.52, 0.0)            # the back wall
    for x, y in ((1.0, 1.0), (1.0, -1.5), (-1.5, 0.0), (6.0, 0.0)):   # behind the walls, far past the end
        assert at(grid, unknown, x, y)
    # Beams out of the open end free only no_return_free_m (2 m): the last pose at x = 1.5 frees to 3.5 m.
    assert at(grid, free, 3.4, 0.0) and at(grid, unknown, 3.7, 0.0)
    assert 0.5 * 4.0 * 1.0 < grid.explored_area_m2() < 25.0


def test_corridor_frontier_is_at_the_open_end():
    grid = corridor_grid()
    frontiers, _ = find_frontiers(grid, np.array([1.5, 0.0]), body_width_m=0.4)
    assert len(frontiers) >= 1
    # Every reachable frontier lies where the free space ends in the corridor's open direction, none
    # along the walls (their cells next to unknown are inside the inflated zone) nor behind the robot.
    for f in frontiers:
        assert 3.0 < f.goal_xy[0] < 3.7 and abs(f.goal_xy[1]) < HALF_WIDTH_M
    # The path to it is about its straight distance (1.5 -> ~3.5 m along the axis).
    assert 1.6 < frontiers[0].path_m < 2.6


def test_raycast_finds_the_walls_the_corridor_scans_left():
    grid = corridor_grid()
    angles = np.radians([90.0, -90.0, 180.0, 0.0])
    # From x = 1 on the axis: both side walls ~0.5 m, the back wall 1.5 m, nothing within 2 m ahead.
    r = grid.raycast(np.array([1.0, 0.0, 0.0]), angles, 2.0)
    assert abs(r[0] - 0.5) < 0.06 and abs(r[1] - 0.5) < 0.06 and abs(r[2] - 1.5) < 0.06 and r[3] == 2.0
    # Turned to face the open end (yaw pi), the bearings turn with the robot.
    r = grid.raycast(np.array([1.0, 0.0, math.pi]), angles, 2.0)
    assert abs(r[3] - 1.5) < 0.06 and r[2] == 2.0


def test_a_beam_frees_only_the_part_a_sensor_sees():
    """Cells before a bin's ``seen_from_m`` (the near part no camera sees) keep what the map holds:
    an obstacle seen there earlier is not cleared by a later beam that passes over it."""
    grid = OccupancyGrid(OccupancyConfig(resolution_m=0.05, size_m=8.0), np.zeros(2))
    ahead = np.zeros(GRID.bins, dtype=bool)
    ahead[GRID.bin_index(np.radians([-0.5, 0.5]))] = True
    seen = np.where(ahead, 0.0, np.inf)              # a sensor that covers the two bins ahead only
    obstacle = Scan(GRID, np.where(ahead, 0.62, GRID.range_max).astype(np.float32))
    for _ in range(3):
        grid.integrate(obstacle, np.zeros(3), seen)
    assert at(grid, grid.occupied(), 0.62, 0.0)
    wall = Scan(GRID, np.where(ahead, 2.0, GRID.range_max).astype(np.float32))   # the obstacle seemingly gone
    near_blind = np.where(ahead, 1.0, np.inf)        # ... but the sensor sees these bins from 1 m on only
    for _ in range(10):
        grid.integrate(wall, np.zeros(3), near_blind)
    assert at(grid, grid.occupied(), 0.62, 0.0) and at(grid, grid.free(), 1.5, 0.0)
    for _ in range(10):
        grid.integrate(wall, np.zeros(3), seen)       # seen all along the beam: cleared
    assert at(grid, grid.free(), 0.62, 0.0)
