"""A global path on an occupancy grid built from the scans seen so far (unseen space is free).

As the BARN Challenge baseline's ``move_base`` does: obstacle cells are marked from scan hits,
inflated (lethal inside the footprint's inscribed radius, a decaying cost out to
``inflation_m``), and an 8-connected A* (``grid_search.path_cells``: a step costs its length
times the cost of the cell it enters) finds the cheapest path. Lethal cells are not walls but
very expensive, so a path always exists (the local planner decides what is safe).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cerlp_vln.grid_search import path_cells


@numba.njit(cache=True)
def _mark(obst_d, occ, cells, radius_cells, res):
    """Mark cells occupied and lower the distance-to-obstacle field around each new one."""
    ny, nx = obst_d.shape
    for n in range(cells.shape[0]):
        i = cells[n, 0]
        j = cells[n, 1]
        if occ[j, i]:
            continue
        occ[j, i] = True
        for dj in range(-radius_cells, radius_cells + 1):
            jj = j + dj
            if jj < 0 or jj >= ny:
                continue
            for di in range(-radius_cells, radius_cells + 1):
                ii = i + di
                if ii < 0 or ii >= nx:
                    continue
                d = math.sqrt(di * di + dj * dj) * res
                if d < obst_d[jj, ii]:
                    obst_d[jj, ii] = d


@dataclass(frozen=True)
class GlobalPathCfg:
    enabled: bool = True
    resolution_m: float = 0.05      # grid cell (m)
    margin_m: float = 6.0           # grid extends this far around start and goal
    inflation_m: float = 0.30       # decaying cost beyond the inscribed radius (README: 0.30 m)
    cost_scale: float = 10.0        # cost = 1 + lethal_cost * exp(-cost_scale * (d - inscribed))
    lethal_cost: float = 50.0
    replan_period_s: float = 0.5
    lookahead_m: float = 2.5        # local goal: this far along the path (>= v_max * sim_time, or fast rollouts overshoot it)
    window_m: float = 2.5           # path points up to this far along it feed the path critic


class OccupancyPlanner:
    """World-frame grid around start and goal; ``update`` with scan points, ``plan`` with A*."""

    def __init__(self, cfg: GlobalPathCfg, start_xy: np.ndarray, goal_xy: np.ndarray, inscribed_m: float):
        self.cfg = cfg
        lo = np.minimum(start_xy, goal_xy) - cfg.margin_m
        hi = np.maximum(start_xy, goal_xy) + cfg.margin_m
        self.origin = lo
        self.nx, self.ny = (np.ceil((hi - lo) / cfg.resolution_m).astype(int) + 1)
        self.inscribed_m = inscribed_m
        self.obst_d = np.full((self.ny, self.nx), np.inf)
        self.occ = np.zeros((self.ny, self.nx), dtype=np.bool_)
        self._radius_cells = int(math.ceil((inscribed_m + cfg.inflation_m) / cfg.resolution_m))

    def cell(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world points -> integer (i, j) cells (may lie outside the grid)."""
        return np.floor((np.asarray(xy) - self.origin) / self.cfg.resolution_m).astype(np.int64)

    def inside(self, ij: np.ndarray) -> np.ndarray:
        return (ij[..., 0] >= 0) & (ij[..., 0] < self.nx) & (ij[..., 1] >= 0) & (ij[..., 1] < self.ny)

    def update(self, points_world: np.ndarray) -> None:
        """Mark scan hits (k, 2) in the world frame as obstacles."""
        ij = self.cell(points_world)
        ij = np.ascontiguousarray(ij[self.inside(ij)])
        if len(ij):
            _mark(self.obst_d, self.occ, ij, self._radius_cells, self.cfg.resolution_m)

    def cost_grid(self) -> np.ndarray:
        """Entry cost per cell: 1 in the open, rising to 1 + lethal_cost inside the inscribed radius."""
        c = self.cfg
        excess = np.maximum(self.obst_d - self.inscribed_m, 0.0)
        cost = 1.0 + c.lethal_cost * np.exp(-c.cost_scale * excess)
        cost[self.obst_d > self.inscribed_m + c.inflation_m] = 1.0
        cost[self.obst_d <= self.inscribed_m] = 1.0 + 20.0 * c.lethal_cost
        return cost

    def plan(self, start_xy: np.ndarray, goal_xy: np.ndarray) -> np.ndarray | None:
        """(k, 2) world-frame path of cell centres from start to goal, or None (off the grid)."""
        s, g = self.cell(start_xy), self.cell(goal_xy)
        if not (self.inside(s) and self.inside(g)):
            return None
        cells = path_cells(self.cost_grid(), s, g)
        if cells is None:
            return None
        return self.origin + (cells + 0.5) * self.cfg.resolution_m
