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

from cerlp_vln.geometry import se2_to_base, se2_to_world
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


def lookahead_point(path_world: np.ndarray, xy: np.ndarray, lookahead_m: float, window_m: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The point ``lookahead_m`` along ``path_world`` (k, 2) from its point nearest ``xy`` (the last
    point if the path is shorter), and the path from there up to ``window_m`` along it."""
    k0 = int(np.argmin(np.hypot(*(path_world - xy).T)))
    seg = np.hypot(*np.diff(path_world[k0:], axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    k_goal = k0 + int(np.searchsorted(along, lookahead_m))
    k_win = k0 + int(np.searchsorted(along, window_m))
    return path_world[min(k_goal, len(path_world) - 1)], path_world[k0:k_win + 1]


class PathFollower:
    """The local goal of a path-following local planner (Nav2's controller on a global plan):
    an occupancy grid of every scan seen this episode (``OccupancyPlanner``), A* re-planned every
    ``replan_period_s``, and the point ``lookahead_m`` along the path. DWA and DCLP share it, so
    both follow the same path from the same scans. A new grid starts when the goal moves > 0.5 m."""

    def __init__(self, cfg: GlobalPathCfg):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._grid: OccupancyPlanner | None = None
        self._path: np.ndarray | None = None
        self._goal_world: np.ndarray | None = None
        self._since_plan_s = math.inf

    def local_goal(self, pose_world: np.ndarray, goal_base: np.ndarray, points_base: np.ndarray, inscribed_m: float,
                   dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        """(local goal (2,), path window (k, 2) or None), both in the base frame; the goal itself and
        None when there is no path (off the grid)."""
        cfg = self.cfg
        pose = np.asarray(pose_world, dtype=float)
        goal_world = se2_to_world(pose, np.asarray(goal_base, dtype=float))
        if self._grid is None or self._goal_world is None or np.hypot(*(goal_world - self._goal_world)) > 0.5:
            self._grid = OccupancyPlanner(cfg, pose[:2], goal_world, inscribed_m)
            self._goal_world, self._path, self._since_plan_s = goal_world, None, math.inf
        if len(points_base):
            self._grid.update(se2_to_world(pose, points_base))
        self._since_plan_s += dt_s
        if self._path is None or self._since_plan_s >= cfg.replan_period_s:
            self._path = self._grid.plan(pose[:2], goal_world)
            self._since_plan_s = 0.0
        if self._path is None:
            return np.asarray(goal_base, dtype=float), None
        local, window = lookahead_point(self._path, pose[:2], cfg.lookahead_m, cfg.window_m)
        return se2_to_base(pose, local), se2_to_base(pose, window)
