"""A global path on an occupancy grid built from the scans seen so far (unseen space is free).

As the BARN Challenge baseline's ``move_base`` does: obstacle cells are marked from scan hits
(with ``clear_free``, freed again where a later beam passes through them: its obstacle layer's
ray-trace clearing, so a person who walked by leaves no trail), inflated (lethal inside the
footprint's inscribed radius, a decaying cost out to ``inflation_m``), and an 8-connected A*
(``grid_search.path_cells``: a step costs its length times the cost of the cell it enters) finds
the cheapest path. Lethal cells are not walls but
very expensive, so a path always exists (the local planner decides what is safe).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numba
import numpy as np

from cerlp_vln.config import non_negative, positive
from cerlp_vln.errors import InputError
from cerlp_vln.geometry import lookahead_point, se2_to_base, se2_to_world
from cerlp_vln.grid_search import path_cells
from cerlp_vln.mapping.occupancy import GridFrame


@numba.njit(cache=True)
def _clear_rays(occ, origin_ij, hits_ij, start_frac):
    """Free the cells each beam passed through, from ``origin_ij`` (2,) to each of ``hits_ij``
    (k, 2), both in fractional cells, up to (not including) the cell it ended in, and only from the
    fraction ``start_frac[n]`` of the way on (0: the whole beam; 1: none of it). Sampled every half
    cell: a corner a beam only grazes may stay marked."""
    ny, nx = occ.shape
    for n in range(hits_ij.shape[0]):
        dx = hits_ij[n, 0] - origin_ij[0]
        dy = hits_ij[n, 1] - origin_ij[1]
        end_i = int(math.floor(hits_ij[n, 0]))
        end_j = int(math.floor(hits_ij[n, 1]))
        steps = int(math.ceil(2.0 * math.hypot(dx, dy)))
        for k in range(steps):
            t = k / steps
            if t < start_frac[n]:
                continue
            i = int(math.floor(origin_ij[0] + t * dx))
            j = int(math.floor(origin_ij[1] + t * dy))
            if i == end_i and j == end_j:
                break
            if 0 <= i < nx and 0 <= j < ny:
                occ[j, i] = False


# The grid is allocated (and distance-transformed, A*-searched) per episode: 4 million cells (a
# 2000 x 2000 square, 100 m across at 5 cm) is far beyond any course, and a few tens of MB.
MAX_GRID_CELLS = 4_000_000


@dataclass(frozen=True)
class GlobalPathCfg:
    enabled: bool = True
    # Grid cell (m): 1 cm is finer than any scan resolves, 1 m coarser than any doorway.
    resolution_m: float = field(default=0.05, metadata={"min": 0.01, "max": 1.0})
    margin_m: float = field(default=6.0, metadata=non_negative())       # grid extends this far around start and goal
    inflation_m: float = field(default=0.30, metadata=non_negative())   # decaying cost beyond the inscribed radius
    # cost = 1 + lethal_cost * exp(-cost_scale * (d - inscribed))
    cost_scale: float = field(default=10.0, metadata=non_negative())
    lethal_cost: float = field(default=50.0, metadata=non_negative())
    replan_period_s: float = field(default=0.5, metadata=non_negative())   # 0: every tick
    # Local goal: this far along the path (>= v_max * sim_time, or fast rollouts overshoot it).
    lookahead_m: float = field(default=2.5, metadata=positive())
    window_m: float = field(default=2.5, metadata=non_negative())   # path up to this far along it feeds the path critic
    # Free cells a beam passed through (false: a hit stays for the episode), as Nav2's obstacle layer
    # clears by ray tracing. With camera scans a beam clears only where a camera saw it
    # (``PlannerInput.seen_from_m``), so a low obstacle no camera sees any more is kept. An option:
    # it lets DWA through BARN with walkers and leaves static BARN as it was (docs/pedestrians.md).
    clear_free: bool = False

    def __post_init__(self) -> None:
        cells = (math.ceil(2.0 * self.margin_m / self.resolution_m) + 1) ** 2
        if cells > MAX_GRID_CELLS:
            raise ValueError(f"margin_m {self.margin_m} at resolution_m {self.resolution_m} makes a grid of "
                             f"{cells:.3g} cells before start and goal are even apart (at most {MAX_GRID_CELLS:.0e})")


class Costmap(GridFrame):
    """Obstacle marks and their inflation cost on a world-frame grid around start and goal (Nav2's
    costmap); ``update`` with scan points, ``plan`` with A*."""

    def __init__(self, cfg: GlobalPathCfg, start_xy: np.ndarray, goal_xy: np.ndarray, inscribed_m: float):
        self.cfg = cfg
        lo = np.minimum(start_xy, goal_xy) - cfg.margin_m
        hi = np.maximum(start_xy, goal_xy) + cfg.margin_m
        nx, ny = (np.ceil((hi - lo) / cfg.resolution_m).astype(int) + 1)
        if float(nx) * float(ny) > MAX_GRID_CELLS:
            raise InputError(f"start and goal {float(np.hypot(*(goal_xy - start_xy))):.0f} m apart need a global-path "
                             f"grid of {float(nx) * float(ny):.3g} cells at global_path.resolution_m "
                             f"{cfg.resolution_m} (at most {MAX_GRID_CELLS:.0e})")
        super().__init__(lo, cfg.resolution_m, (ny, nx))
        self.inscribed_m = inscribed_m
        self.occ = np.zeros((self.ny, self.nx), dtype=np.bool_)
        self._obst_d: np.ndarray | None = None        # distance to the nearest marked cell, made when asked

    def update(self, points_world: np.ndarray, origin_world: np.ndarray | None = None,
               clear_from_m: np.ndarray | None = None) -> None:
        """Mark scan hits (k, 2) in the world frame as obstacles; with the sensor's ``origin_world``
        (and ``clear_free``), first free the cells the beams to them passed through, each only beyond
        ``clear_from_m`` (k,) along it (where a camera saw it; None: the whole beam, as a lidar's)."""
        pts = np.asarray(points_world, dtype=float).reshape(-1, 2)
        if origin_world is not None and self.cfg.clear_free and len(pts):
            res = self.cfg.resolution_m
            origin = np.asarray(origin_world, dtype=float)
            start = np.zeros(len(pts))
            if clear_from_m is not None:
                length = np.maximum(np.hypot(*(pts - origin).T), 1e-9)
                start = np.clip(np.nan_to_num(np.asarray(clear_from_m, dtype=float), nan=np.inf) / length, 0.0, 1.0)
            _clear_rays(self.occ, (origin - self.origin) / res, np.ascontiguousarray((pts - self.origin) / res), start)
        ij = self.cell(pts)
        ij = ij[self.inside(ij)]
        self.occ[ij[:, 1], ij[:, 0]] = True
        self._obst_d = None

    @property
    def obst_d(self) -> np.ndarray:
        """(ny, nx) distance (m) from each cell centre to the nearest marked cell's centre."""
        if self._obst_d is None:
            free = (~self.occ).astype(np.uint8)
            self._obst_d = (cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float64)
                            * self.cfg.resolution_m) if not free.all() else np.full(free.shape, np.inf)
        return self._obst_d

    def cost_grid(self) -> np.ndarray:
        """Entry cost per cell: 1 in the open, rising to 1 + lethal_cost inside the inscribed radius."""
        c = self.cfg
        obst_d = self.obst_d
        excess = np.maximum(obst_d - self.inscribed_m, 0.0)
        cost = 1.0 + c.lethal_cost * np.exp(-c.cost_scale * excess)
        cost[obst_d > self.inscribed_m + c.inflation_m] = 1.0
        cost[obst_d <= self.inscribed_m] = 1.0 + 20.0 * c.lethal_cost
        return cost

    def plan(self, start_xy: np.ndarray, goal_xy: np.ndarray) -> np.ndarray | None:
        """(k, 2) world-frame path of cell centres from start to goal, or None (off the grid)."""
        s, g = self.cell(start_xy), self.cell(goal_xy)
        if not (self.inside(s) and self.inside(g)):
            return None
        cells = path_cells(self.cost_grid(), s, g)
        if cells is None:
            return None
        return self.center_world(cells)


class PathFollower:
    """The local goal of a path-following local planner (Nav2's controller on a global plan):
    a costmap of every scan seen this episode (``Costmap``), A* re-planned every
    ``replan_period_s``, and the point ``lookahead_m`` along the path. DWA and DCLP share it, so
    both follow the same path from the same scans. A new grid starts when the goal moves > 0.5 m."""

    def __init__(self, cfg: GlobalPathCfg):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._grid: Costmap | None = None
        self._path: np.ndarray | None = None
        self._goal_world: np.ndarray | None = None
        self._since_plan_s = math.inf

    def local_goal(self, pose_world: np.ndarray, goal_base: np.ndarray, points_base: np.ndarray, inscribed_m: float,
                   dt_s: float, clear_from_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """(local goal (2,), path window (k, 2) or None), both in the base frame; the goal itself and
        None when there is no path (off the grid). ``clear_from_m``: per point, where along its beam
        the grid may be cleared (``Costmap.update``)."""
        cfg = self.cfg
        pose = np.asarray(pose_world, dtype=float)
        goal_world = se2_to_world(pose, np.asarray(goal_base, dtype=float))
        if self._grid is None or self._goal_world is None or np.hypot(*(goal_world - self._goal_world)) > 0.5:
            self._grid = Costmap(cfg, pose[:2], goal_world, inscribed_m)
            self._goal_world, self._path, self._since_plan_s = goal_world, None, math.inf
        if len(points_base):        # the scan's origin is the base frame's
            self._grid.update(se2_to_world(pose, points_base), pose[:2], clear_from_m)
        self._since_plan_s += dt_s
        if self._path is None or self._since_plan_s >= cfg.replan_period_s:
            self._path = self._grid.plan(pose[:2], goal_world)
            self._since_plan_s = 0.0
        if self._path is None:
            return np.asarray(goal_base, dtype=float), None
        local, window = lookahead_point(self._path, pose[:2], cfg.lookahead_m, cfg.window_m)
        return se2_to_base(pose, local), se2_to_base(pose, window)

    def point_along(self, pose_world: np.ndarray, distance_m: float) -> np.ndarray | None:
        """(2,) world frame: the point ``distance_m`` along the current path from the robot (another
        follower's lookahead on the same path, e.g. dclp-path's); None before a path exists."""
        if self._path is None:
            return None
        return lookahead_point(self._path, np.asarray(pose_world, dtype=float)[:2], distance_m)[0]
