"""A global path on an occupancy grid built from the scans seen so far (unseen space is free).

As the BARN Challenge baseline's ``move_base`` does: obstacle cells are marked from scan hits,
inflated (lethal inside the footprint's inscribed radius, a decaying cost out to
``inflation_m``), and an 8-connected A* finds the cheapest path. Lethal cells are not walls but
very expensive, so a path always exists (the local planner decides what is safe).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numba
import numpy as np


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


@numba.njit(cache=True)
def _astar(cost, start, goal):
    """8-connected A* over per-cell entry costs (>= 1); returns (k, 2) cells (i, j) or empty."""
    ny, nx = cost.shape
    g = np.full(ny * nx, np.inf)
    parent = np.full(ny * nx, -1, dtype=np.int64)
    closed = np.zeros(ny * nx, dtype=np.bool_)
    s = start[1] * nx + start[0]
    t = goal[1] * nx + goal[0]
    g[s] = 0.0
    heap = [(0.0, s)]
    while len(heap) > 0:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        if u == t:
            break
        ui = u % nx
        uj = u // nx
        for dj in range(-1, 2):
            for di in range(-1, 2):
                if di == 0 and dj == 0:
                    continue
                vi = ui + di
                vj = uj + dj
                if vi < 0 or vi >= nx or vj < 0 or vj >= ny:
                    continue
                v = vj * nx + vi
                if closed[v]:
                    continue
                step = 1.4142135623730951 if di != 0 and dj != 0 else 1.0
                nd = g[u] + step * cost[vj, vi]
                if nd < g[v]:
                    g[v] = nd
                    parent[v] = u
                    h = math.sqrt((vi - goal[0]) ** 2 + (vj - goal[1]) ** 2)
                    heapq.heappush(heap, (nd + h, v))
    if not closed[t]:
        return np.zeros((0, 2), dtype=np.int64)
    n = 0
    u = t
    while u != -1:
        n += 1
        u = parent[u]
    out = np.zeros((n, 2), dtype=np.int64)
    u = t
    for k in range(n - 1, -1, -1):
        out[k, 0] = u % nx
        out[k, 1] = u // nx
        u = parent[u]
    return out


@dataclass(frozen=True)
class GlobalPathCfg:
    enabled: bool = True
    resolution_m: float = 0.05      # grid cell (m)
    margin_m: float = 6.0           # grid extends this far around start and goal
    inflation_m: float = 0.30       # decaying cost beyond the inscribed radius (README: 0.30 m)
    cost_scale: float = 10.0        # cost = 1 + lethal_cost * exp(-cost_scale * (d - inscribed))
    lethal_cost: float = 50.0
    replan_period_s: float = 0.5
    lookahead_m: float = 1.0        # local goal: this far along the path from the robot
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
        cells = _astar(self.cost_grid(), s, g)
        if len(cells) == 0:
            return None
        return self.origin + (cells + 0.5) * self.cfg.resolution_m
