"""Shortest collision-free path length from a start to a goal region, for SPL.

A grid of ``resolution_m`` over the world's bounds; a cell is free when the robot's inscribed
circle (half its width) centred there clears every obstacle; 8-connected Dijkstra
(``grid_search.distance_to_region``) from the start to the nearest goal cell. The result is a
lower bound a real robot's path is compared against (SPL, Anderson et al. 2018:
success * l / max(p, l)).
"""

from __future__ import annotations

import math

import numpy as np

from cerlp_vln.grid_search import distance_from, distance_to_region
from cerlp_vln.sim.world_spec import WorldSpec


def clearance_m(world: WorldSpec, points: np.ndarray) -> np.ndarray:
    """(n,) distance from each (n, 2) point to the nearest obstacle surface (negative inside)."""
    d = np.full(len(points), np.inf)
    for cx, cy, r in world.circles:
        d = np.minimum(d, np.hypot(points[:, 0] - cx, points[:, 1] - cy) - r)
    for cx, cy, hx, hy, yaw in world.boxes:
        c, s = math.cos(yaw), math.sin(yaw)
        lx = c * (points[:, 0] - cx) + s * (points[:, 1] - cy)
        ly = -s * (points[:, 0] - cx) + c * (points[:, 1] - cy)
        qx, qy = np.abs(lx) - hx, np.abs(ly) - hy
        outside = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0))
        d = np.minimum(d, outside + np.minimum(np.maximum(qx, qy), 0.0))
    return d


def shortest_path_m(world: WorldSpec, start_xy: np.ndarray, goal_mask_fn, radius_m: float,
                    resolution_m: float = 0.1) -> float:
    """Length of the shortest 8-connected grid path from ``start_xy`` to a cell where
    ``goal_mask_fn(points (n, 2)) -> bool (n,)`` holds, keeping ``radius_m`` clearance; inf if none."""
    pts, free, (i0, j0), start_offset = _grid(world, start_xy, radius_m, resolution_m)
    goal = (goal_mask_fn(pts).reshape(free.shape)) & free
    if not goal.any():
        return math.inf
    # Free cells cost 1 per metre, blocked ones are walls (the start cell may be blocked: under
    # the entry model its own cost never counts).
    cost = np.where(free, 1.0, np.inf)
    return distance_to_region(cost, (i0, j0), goal, resolution_m) + start_offset


def _grid(world: WorldSpec, start_xy: np.ndarray, radius_m: float, resolution_m: float):
    """The cells' centres (n, 2), which are free (ny, nx), the start's cell (i, j) and its offset (m)."""
    x0, y0, x1, y1 = world.bounds()
    xs = np.arange(x0, x1 + resolution_m, resolution_m)
    ys = np.arange(y0, y1 + resolution_m, resolution_m)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = (clearance_m(world, pts) >= radius_m).reshape(gx.shape)
    j0 = int(np.clip(round((start_xy[1] - y0) / resolution_m), 0, len(ys) - 1))
    i0 = int(np.clip(round((start_xy[0] - x0) / resolution_m), 0, len(xs) - 1))
    return pts, free, (i0, j0), math.hypot(xs[i0] - start_xy[0], ys[j0] - start_xy[1])


def errand_shortest_m(world: WorldSpec, start_xy: np.ndarray, goal_mask_fns: list, radius_m: float,
                      resolution_m: float = 0.1) -> float:
    """Length of the shortest grid path from ``start_xy`` through a cell of each goal region in
    order (``goal_mask_fns``, as ``shortest_path_m`` takes one): each leg's distance field starts
    from the cells of the previous region at the cost of reaching them; inf if any is out of reach."""
    pts, free, (i0, j0), start_offset = _grid(world, start_xy, radius_m, resolution_m)
    cost = np.where(free, 1.0, np.inf)
    g = np.full(cost.shape, np.inf)
    g[j0, i0] = start_offset
    for fn in goal_mask_fns:
        g = distance_from(cost, g, resolution_m)
        goal = fn(pts).reshape(free.shape) & free
        g = np.where(goal, g, np.inf)
        if not np.isfinite(g).any():
            return math.inf
    return float(g.min())
